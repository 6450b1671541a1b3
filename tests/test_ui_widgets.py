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
from uarm_tui.sim import glyphs
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.ui.models.frames import SceneFrame, move_frames, snapshot_of, start_snapshot
from uarm_tui.ui.models.history import CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE
from uarm_tui.ui.widgets.chart import draw_chart, resample
from uarm_tui.ui.widgets.heatmap import fmt
from uarm_tui.ui.widgets.lines import plain
from uarm_tui.ui.widgets.scene_view import draw_scene
from uarm_tui.ui.widgets.strip import COLOURS, draw_strip

SCENE = SceneConfig()
ROOT = __import__('pathlib').Path(__file__).resolve().parents[1]


def _views_and_status(lines) -> tuple[str, str]:
    """The drawing (above the status) and the status with the legend."""
    text = plain(lines)
    at = text.index("gripper (")
    return text[:at], text[at:]


def test_the_scene_shows_a_toppled_object_and_a_displaced_bin():
    s = start_snapshot(SCENE)
    calm, words = _views_and_status(draw_scene(SCENE, SceneFrame(s), 120, 30))
    assert glyphs.TOPPLED not in calm and "bin in place" in words and "G" in calm and "height 0.14 m" in words
    broken = dataclasses.replace(s, object=(-0.27, -0.11, 0.0), object_status="toppled", bin=(-0.222, -0.085, 0.3))
    drawn, words = _views_and_status(draw_scene(SCENE, SceneFrame(broken), 120, 30))
    assert glyphs.TOPPLED in drawn and "TOPPLED" in words and "bin DISPLACED 9.4 mm +17°" in words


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


# --- one drawing vocabulary, to scale, legend always visible --------------------------------

SIZES_OF_PANELS = ((40, 20), (48, 20), (66, 14), (68, 16), (116, 30), (160, 60))


def _column_rows(lines, glyph: str, col: int) -> int:
    return sum(1 for line in lines if col < len(line) and line[col] == glyph)


def test_every_glyph_the_scene_draws_is_in_its_legend():
    import string

    s = start_snapshot(SCENE)
    frames = [
        SceneFrame(s, trail=((-0.30, -0.10, 0.14), (-0.30, -0.10, 0.10)), caption="c"),
        SceneFrame(dataclasses.replace(s, object=(-0.27, -0.11, 0.0), object_status="toppled"), caption="c"),
        SceneFrame(dataclasses.replace(s, object=(-0.40, -0.10, 0.0), object_status="outside"), caption="c"),
    ]
    for width, height in SIZES_OF_PANELS:
        for frame in frames:
            drawn, words = _views_and_status(draw_scene(SCENE, frame, width, height))
            legend = words.splitlines()[-3:]
            named = {g for line in legend for item in line.split("  ") if item for g in item.split(" ")[0]}
            marks = set(drawn) - set(string.ascii_lowercase + string.digits + "()+-.→↑ \n")  # not the titles' and labels' letters
            assert marks - {"G", "E", "H"} <= named, (width, height, marks - named)
            assert glyphs.POINT in named and glyphs.PATH in named and glyphs.OBJECT in named


def test_heights_are_to_scale_in_the_side_view():
    """The 0.04 m object takes half the rows of the 0.08 m walls, at every scale."""
    s = start_snapshot(SCENE)
    assert SCENE.object.height * 2 == SCENE.bin.height
    for width, height in SIZES_OF_PANELS:
        lines, _ = _views_and_status(draw_scene(SCENE, SceneFrame(s, caption="c"), width, height))
        lines = lines.splitlines()
        stacked = not any("top view" in line and "side view" in line for line in lines) and lines[0].startswith("top view")
        side = lines[next(i for i, line in enumerate(lines) if line.startswith("side view")):] if stacked else lines
        rightmost = lambda glyph: max(line.rindex(glyph) for line in side if glyph in line)  # the side view's column
        object_rows = _column_rows(side, glyphs.OBJECT, rightmost(glyphs.OBJECT))
        wall_rows = _column_rows(side, glyphs.WALL, rightmost(glyphs.WALL))
        assert object_rows >= 1 and wall_rows == 2 * object_rows, (width, height, object_rows, wall_rows)


def test_the_plain_drawings_draw_the_bin_walls_and_name_their_glyphs():
    """The ansi mode and replay --print: walls in both views, the shared legend."""
    from rich.console import Console

    from uarm_tui.replay.format import load_replay
    from uarm_tui.replay.printing import render_replay
    from uarm_tui.sim.render import LEGEND as PLAIN_LEGEND, draw

    lines = draw(SCENE, start_snapshot(SCENE))
    top = [line.split("   ")[0] for line in lines if line.startswith("y")]
    side = [line.split("   ")[1] for line in lines if line.startswith("y")] + [line.strip() for line in lines if line.strip().startswith("z")]
    assert any(glyphs.WALL in row for row in top) and any(glyphs.WALL in row for row in side)
    assert lines[-1] == PLAIN_LEGEND and f"{glyphs.WALL} bin wall" in PLAIN_LEGEND
    console = Console(width=120, record=True)
    console.print(render_replay(load_replay(ROOT / "replays" / "default-test.jsonl"), width=120))  # the width it prints at
    printed = console.export_text()
    drawing = printed[printed.index("final state"):]
    assert sum(line.count(glyphs.WALL) for line in drawing.splitlines() if "y-0." in line) >= 8  # the top view's walls
    assert PLAIN_LEGEND in printed


def test_an_object_pushed_out_of_the_view_is_marked_at_its_edge_not_over_the_labels():
    s = start_snapshot(SCENE)
    out = dataclasses.replace(s, object=(-0.40, -0.10, 0.0), object_status="outside")
    for width, height in SIZES_OF_PANELS:
        drawn, _ = _views_and_status(draw_scene(SCENE, SceneFrame(out, caption="c"), width, height))
        for line in drawn.splitlines():
            for label in ("-.06", "-.08", "-.10", "-.12", "+.00", "+.02"):
                if line.startswith(label):
                    assert line[:5] == label + " ", line  # the label and its space are whole
        assert glyphs.OFF_VIEW["left"] in drawn and glyphs.OBJECT not in drawn


def test_the_drawing_keeps_its_place_when_the_status_wraps():
    from types import SimpleNamespace

    from uarm_tui.ui.models.frames import caption_of

    s = start_snapshot(SCENE)
    rec = SimpleNamespace(index=12, label="move (-0.30, -0.08, 0.10)", explored=False, reward=-10.25, rule=10, rule_name="bin_displaced")
    moved = dataclasses.replace(s, object=(-0.27, -0.11, 0.02), object_status="toppled", bin=(-0.222, -0.085, 0.3))
    for width, height in SIZES_OF_PANELS:
        calm = draw_scene(SCENE, SceneFrame(s, caption="ready"), width, height)
        busy = draw_scene(SCENE, SceneFrame(moved, caption=caption_of(rec, 100)), width, height)
        views = lambda lines: [line.plain for line in lines[: next(i for i, l in enumerate(lines) if l.plain.startswith("gripper"))]]
        assert len(views(calm)) == len(views(busy)) and views(calm)[0] == views(busy)[0], (width, height)
        legend_at = lambda lines: next(i for i, l in enumerate(lines) if l.plain.startswith("G open"))
        assert legend_at(calm) == legend_at(busy), (width, height)  # the legend stays put


def test_the_pick_from_map_draws_each_bin_at_its_own_position():
    """Bins stand between lattice points (x = -0.25, -0.21): each mark sits where its
    map's x axis puts that x, not in the nearest lattice column."""
    from uarm_tui.ui.models.pickmap_model import LayoutMark, PickMap
    from uarm_tui.ui.widgets.pickmap import draw_pickmap

    marks = (
        LayoutMark(0, (-0.30, -0.10), (-0.25, -0.09), True, True, 6, 6),
        LayoutMark(1, (-0.28, -0.10), (-0.21, -0.09), False, False, 100, 6),
    )
    lines = [line.plain for line in draw_pickmap(SCENE, PickMap(10, marks), 100, 30)]
    title = next(line for line in lines if "bin positions" in line)
    left = title.index("bin positions")
    rows = lines[lines.index(title) + 1 :]
    mark_row = next(line for line in rows if "-.09" in line[left:])
    axis = next(line for line in rows if line[left:].strip().startswith("-.") and "-.09" not in line[left:])
    labels = [(axis.index(text, left), float(text.replace(".", "0.", 1))) for text in axis[left:].split()]
    (c0, x0), (c1, x1) = labels[0], labels[-1]
    x_at = lambda col: x0 + (col - c0) / (c1 + 3 - c0) * (x1 - x0)  # the last label ends under its column
    for glyph, want in (("✓", -0.25), ("✕", -0.21)):
        col = mark_row.index(glyph, left)
        assert abs(x_at(col) - want) < 1e-9, (glyph, x_at(col), want)


def test_a_short_chart_keeps_its_level_readable():
    """In 4 lines: 3 plot rows (max, middle, min), the episodes on the title line."""
    lines = plain(draw_chart("reward per episode", list(range(1, 101)), [-10.0] * 50 + [12.0] * 50, 60, 4)).splitlines()
    assert len(lines) == 4 and "ep 1–ep 100" in lines[0]
    plot = lines[1:]
    assert [line.lstrip().split("┤")[0].split("┼")[0] for line in plot] == ["12", "0", "-10"]


def test_the_metrics_say_what_a_new_table_and_the_speed_are_in_words():
    """A table nothing was learnt into is not "saved" (issue 20), and one episode a second is singular."""
    from uarm_tui.learn.run_state import Progress
    from uarm_tui.ui.models.history import EpisodeHistory
    from uarm_tui.ui.widgets.metrics import MetricsState, metrics_lines

    def text(**kw) -> str:
        base = dict(progress=Progress(), epsilon=0.3, max_episodes=10_000, table_rows=0, mode="running", pace="full speed",
                    rates=None, table_name="new", unsaved=False, stop_note="")
        return "\n".join(line.plain if hasattr(line, "plain") else str(line) for line in metrics_lines(MetricsState(**{**base, **kw}), EpisodeHistory(), 60))

    fresh = text()
    assert "nothing learnt yet" in fresh and " saved" not in fresh
    assert "unsaved" in text(table_rows=3, unsaved=True, progress=Progress(episodes=2))
    assert "saved" in text(table_rows=184, table_name="default.npz", progress=Progress(episodes=2502))
    speed = text(rates=(1.0, 12345.0))
    assert "1 episode/s" in speed and "12,345 steps/s" in speed


def test_a_bin_only_touched_says_so_and_no_turn_is_signed_minus_zero():
    s = start_snapshot(SCENE)
    hx, hy = SCENE.bin.x, SCENE.bin.y
    touched = dataclasses.replace(s, object_status="bin_displaced", bin=(hx + 0.0001, hy, -0.003))  # 0.1 mm, -0.17°
    _, words = _views_and_status(draw_scene(SCENE, SceneFrame(touched), 120, 30))
    assert "bin DISPLACED (touched: 0.1 mm, 0°)" in words and "-0°" not in words
    turned = dataclasses.replace(s, object_status="bin_displaced", bin=(hx + 0.0001, hy, -0.2))  # 0.1 mm, -11°
    _, words = _views_and_status(draw_scene(SCENE, SceneFrame(turned), 120, 30))
    assert "bin DISPLACED 0.1 mm -11°" in words


def test_heatmap_cursor_shows_at_most_three_decimals_as_the_other_values():
    from uarm_tui.ui.models.heatmap_model import action_view
    from uarm_tui.ui.widgets.heatmap import Heatmap

    env = PickPlaceEnv(SCENE)
    values = [-9.0] * env.lattice.n_actions
    values[5] = -0.123456  # a learnt value: six decimals of noise
    heat = Heatmap()
    heat.show(action_view(env.lattice, values, "t"))
    assert heat.cursor == 5 and heat.cursor_text().endswith("Q = -0.123  (greedy)"), heat.cursor_text()


def test_a_chart_of_one_episode_names_it_once_on_its_axis():
    from uarm_tui.ui.widgets.chart import draw_chart

    axis = draw_chart("reward", [7], [3.0], 40, 6)[-1].plain
    assert axis.count("ep 7") == 1, axis
