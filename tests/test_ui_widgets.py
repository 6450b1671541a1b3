"""The dashboard's drawings, checked as text: the scene (failures visible), the
animation frames of a move, the charts' axes and the episode strip."""

from __future__ import annotations

import dataclasses
import random
from types import SimpleNamespace

from uarm_tui.learn.agents import make_agent
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import run_episode
from uarm_tui.learn.qtable import QTable
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.ui.models.frames import SceneFrame, move_frames, snapshot_of, start_snapshot
from uarm_tui.ui.models.history import CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE
from uarm_tui.ui.widgets.chart import draw_chart, resample
from uarm_tui.ui.widgets.heatmap import fmt
from uarm_tui.ui.widgets.lines import plain
from uarm_tui.ui.widgets.scene_view import LEGEND, draw_scene
from uarm_tui.ui.widgets.strip import COLOURS, draw_strip

SCENE = SceneConfig()


def test_the_scene_shows_a_toppled_object_and_a_displaced_bin():
    s = start_snapshot(SCENE)
    calm = plain(draw_scene(SCENE, SceneFrame(s), 120, 30)).replace(LEGEND, "")
    assert "✕" not in calm and "bin in place" in calm and "G" in calm and "height 0.14 m" in calm
    broken = dataclasses.replace(s, object=(-0.27, -0.11, 0.0), object_status="toppled", bin=(-0.222, -0.085, 0.3))
    text = plain(draw_scene(SCENE, SceneFrame(broken), 120, 30)).replace(LEGEND, "")
    assert "✕" in text and "TOPPLED" in text and "bin DISPLACED 9.4 mm +17°" in text


def test_the_scene_fits_small_panels_and_falls_back_to_words():
    s = start_snapshot(SCENE)
    for width, height in ((38, 11), (60, 20), (120, 40)):
        lines = draw_scene(SCENE, SceneFrame(s, caption="c"), width, height)
        assert len(lines) <= height and all(len(line) <= width for line in lines[:-3])
        assert "top view" in plain(lines)
    tiny = plain(draw_scene(SCENE, SceneFrame(s), 20, 4))
    assert "top view" not in tiny and tiny.startswith("gripper")


def test_a_move_is_animated_along_its_recorded_path_and_a_held_object_travels_with_it():
    env = PickPlaceEnv(SCENE)
    table = QTable(env.observation_space.n, env.action_space.n)
    agent = make_agent("qlearning", table, LearnConfig())
    r = run_episode(env, agent, 1, 1.0, random.Random(3), record=True)
    rec = next(s for s in r.steps if s.path)
    before = start_snapshot(SCENE)
    frames = move_frames(before, rec, 8)
    assert 2 <= len(frames) <= 9
    trails = [f.trail for f in frames]
    assert all(t == rec.path[: len(t)] for t in trails) and trails[-1] == rec.path  # growing along the path
    assert frames[-1].snapshot == snapshot_of(rec)
    assert [f.snapshot.gripper for f in frames[:-1]] == [t[-1] for t in trails[:-1]]
    holding = dataclasses.replace(before, engaged=True, holding=True, object_status="held", object=(before.gripper[0], before.gripper[1], before.gripper[2] - 0.02))
    carried = move_frames(holding, rec, 8)
    for f in carried[:-1]:
        g, o = f.snapshot.gripper, f.snapshot.object
        assert abs((g[2] - o[2]) - 0.02) < 1e-12 and g[:2] == o[:2]


def test_charts_label_their_axes():
    lines = plain(draw_chart("reward per episode", list(range(101, 201)), [-10.0] * 50 + [12.0] * 50, 60, 6)).splitlines()
    assert lines[0].startswith("reward per episode  last 12")
    assert lines[1].lstrip().startswith("12┤") and lines[4].lstrip().startswith("-10┤")
    assert "0┼" in "".join(lines)  # the zero line is marked
    assert lines[-1].strip().startswith("└ep 101") and lines[-1].rstrip().endswith("ep 200")
    assert resample([1, 2, 3, 4], 2) == [1.5, 3.5] and resample([1, 2], 5) == [1.0, 2.0]


def test_strip_colours_follow_the_report_legend():
    lines = draw_strip([CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE] * 3, 70, 4)
    blocks = lines[1:-1]
    assert [line.plain for line in blocks] == ["█" * 9, ""]
    assert [style for _, style in blocks[0].runs] == [COLOURS[CLEAN_SUCCESS], COLOURS[EXPLORED_SUCCESS], COLOURS[FAILURE]] * 3
    assert lines[-1].plain == "█ success, only exploitation  █ success with exploration  █ failure"


def test_the_strip_legend_fits_any_width_in_shorter_words():
    for width in (80, 50, 40, 30, 16):
        lines = draw_strip([FAILURE] * 200, width, 5)
        assert all(len(line) <= width for line in lines), width
        key = " ".join(line.plain for line in lines if "█ " in line.plain)
        assert key.count("█ ") == 3 and "failure" in key, (width, key)
    assert "█ success, greedy  █ success, explored  █ failure" in plain(draw_strip([], 50, 4))


def test_numbers_fit_their_cells():
    assert fmt(3.14159, 5) == " 3.14" and fmt(-10.0, 4) == " -10" and fmt(12.0, 3) == " 12" and fmt(-0.001, 4) == "0.00"


def _top_view_rows(lines: list[str]) -> dict[str, str]:
    """The top view's rows by their y label (the text left of the side view)."""
    rows = {}
    for line in lines:
        label = line[:4]
        if label.startswith("-.") and "+." in line:
            rows[label] = line[5 : line.index("+.")].rstrip()
    return rows


def test_the_top_view_draws_the_bin_open_at_every_size():
    """The bin spans y -0.115 to -0.065 with walls 0.005 thick: rows y = -0.08 and
    -0.10 cross its opening, so between its side walls they are not wall."""
    b = SCENE.bin
    for width, height in ((62, 15), (120, 40), (40, 13), (56, 17)):
        lines = plain(draw_scene(SCENE, SceneFrame(start_snapshot(SCENE)), width, height)).splitlines()
        rows = _top_view_rows(lines)
        assert set(rows) == {"-.06", "-.08", "-.10", "-.12"}, (width, rows)
        for y in ("-.08", "-.10"):
            row = rows[y]
            inside = row[row.index("▒") : row.rindex("▒") + 1].strip("▒")
            assert inside and "▒" not in inside, (width, y, row)  # wall, opening, wall
        if height < 20:  # one line per lattice step: the outer rows cross the front and back walls
            for y in ("-.06", "-.12"):
                assert "▒▒▒" in rows[y], (width, y, rows[y])
    assert b.half_depth - b.wall > 0.015  # the opening really spans both rows


def test_an_object_carried_into_the_bin_stays_drawn_in_the_gripper():
    """Carrying the object low into a wall displaces the bin: the episode ends with
    the object hanging in the closed gripper, which is how it is drawn (held, H),
    not as an object floating on its own beside an empty gripper."""
    from uarm_tui.sim.interface import Place

    env = PickPlaceEnv(SCENE)
    env.reset(seed=0)
    lat = env.lattice
    label = {env.action_label(a): a for a in range(lat.n_actions)}
    for name in ("move (-0.30, -0.10, 0.02)", "engage", "move (-0.30, -0.10, 0.04)", "move (-0.24, -0.10, 0.04)"):
        _, _, terminated, _, info = env.step(label[name])
    assert terminated and info["rule_name"] == "bin_displaced" and info["object"][2] > 0.01
    rec = SimpleNamespace(
        gripper=info["gripper"], engaged=info["state"]["engaged"], holding=info["state"]["object"] == Place.HELD,
        object=info["object"], object_status=info["state"]["object"], bin=info["bin"],
    )
    snap = snapshot_of(rec)
    assert snap.holding and snap.object == info["object"]
    text = plain(draw_scene(SCENE, SceneFrame(snap), 120, 30))
    assert "holding" in text and "object held" in text and "bin DISPLACED" in text
    top = _top_view_rows(text.splitlines())["-.10"]
    assert "H" in top and "●" not in top  # one mark, the holding gripper


def test_a_constant_series_still_draws_its_bars():
    for value in (12.0, -10.0):
        lines = plain(draw_chart("reward per episode", list(range(1, 51)), [value] * 50, 40, 6)).splitlines()
        plot = "".join(line.split("┤", 1)[1] if "┤" in line else line.split("┼", 1)[-1] for line in lines[1:-1])
        assert plot.count("█") >= 40, (value, lines)  # every column drawn, full height
        top = lines[1]
        assert top.lstrip().startswith(f"{value:g}┤")  # the value itself labels the top
    # zero is drawn as zero (empty columns over a 0 floor): tests/test_ui_training.py


def test_numbers_on_screen_are_for_people():
    from uarm_tui.ui.models.frames import caption_of
    from uarm_tui.numbers import count, signed, value

    assert value(5.943999999999999) == "5.944" and value(0.1 + 0.2) == "0.3" and value(-0.0) == "0"
    assert signed(-0.27999999999999997) == "-0.28" and signed(12.0) == "+12" and count(10246) == "10,246"
    rec = SimpleNamespace(index=3, label="move (-0.30, -0.10, 0.02)", explored=True, reward=-0.27999999999999997, rule=8, rule_name="default")
    assert caption_of(rec, 5) == "step 3/5: move (-0.30, -0.10, 0.02) · explored · reward -0.28 (rule 8 default)"
    lines = plain(draw_chart("t", [10_246, 10_346], [1.0, 2.0], 40, 5)).splitlines()
    assert "ep 10,246" in lines[-1] and "ep 10,346" in lines[-1]


def test_heatmap_cursor_shows_a_value_without_float_noise():
    from uarm_tui.ui.models.heatmap_model import action_view
    from uarm_tui.ui.widgets.heatmap import Heatmap

    env = PickPlaceEnv(SCENE)
    values = [0.0] * env.lattice.n_actions
    values[5] = 5.943999999999999
    heat = Heatmap()
    heat.show(action_view(env.lattice, values, "t"))
    assert heat.cursor == 5 and heat.cursor_text().endswith("Q = 5.944  (greedy)")
