"""The dashboard on a uniform scene (issue 33, ``scenes/anywhere.toml``): a training
episode's drawn layout (index -1) in the scene view and the heatmap, never
``layouts[-1]``; the pick-from map as a density of drawn episodes by position
beside the check sample; play mode in a drawn layout, saved as a replay that
verifies. Each reference is computed apart from the dashboard: a fresh
environment reset with the episode's reset seed, a headless run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.learn.config import load_learn
from uarm_tui.learn.episode import reset_seed
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.replay.format import load_replay
from uarm_tui.replay.verify import verify_replay
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.factory import glyphs, load_scene, paint_top, scene_model
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.frames import start_snapshot
from uarm_tui.ui.models.pickmap_model import Density, LayoutMark, PickMap
from uarm_tui.ui.models.play import PlayEpisode, benchmarks, save_play_replay
from uarm_tui.ui.widgets.pickmap import PickMapView, draw_pickmap
from uarm_tui.ui.widgets.scene_view import SceneView

from ui_helpers import press, run_async, screen_text, wait_for

ROOT = Path(__file__).resolve().parents[1]
# scenes/anywhere.toml, episodes cut short (a few actions each: the drawing is what is tested)
ANYWHERE = dataclasses.replace(load_scene(ROOT / "scenes" / "anywhere.toml"), max_actions=40)
# its [learn] too (novelty = "egocentric": a uniform scene's states never repeat), never stopping
LEARN = dataclasses.replace(load_learn(ROOT / "scenes" / "anywhere.toml"), min_episodes=10**6, max_episodes=10**6)
AGENT = "linear-q"  # a feature learner without torch: fast to start


@pytest.fixture(scope="module")
def model() -> SceneModel:
    return scene_model(ANYWHERE)


def app_on(tmp_path: Path, model: SceneModel) -> UarmApp:
    ctx = DashboardContext(ANYWHERE, LEARN, 0, agent=AGENT, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=model)
    return UarmApp(ctx)


async def train(pilot, n: int) -> None:
    screen = pilot.app.screen
    for _ in range(n):
        screen.session.step_episode()
    await wait_for(pilot, lambda: screen.frame.progress.episodes == n and not screen.session.busy, what=f"{n} episodes")


def drawn(episode: int) -> dict:
    """Training episode ``episode``'s layout (seed 0), drawn again by a fresh environment."""
    _, info = PickPlaceEnv(ANYWHERE).reset(seed=reset_seed(0, episode))
    assert info["layout"]["index"] == -1
    return info["layout"]


@run_async
async def test_a_drawn_episode_is_shown_in_its_own_layout_not_the_last_check_layout(tmp_path, model):
    app = app_on(tmp_path, model)
    async with app.run_test(size=(120, 40)) as pilot:
        screen = app.screen
        assert "check layout 0: object (" in screen_text(app)  # before any episode: the check sample's first
        await train(pilot, 1)
        frame = screen.query_one(SceneView).frame
        text = screen_text(app)
        heat = screen.frame.heat
        q_obs = screen.frame.q_obs
    lay = drawn(1)
    assert frame.layout == lay  # before the fix: layouts[-1], check layout 59
    (ox, oy), (bx, by) = lay["object"], lay["bin"]
    assert f"drawn layout: object ({ox:+.3f}, {oy:+.3f}) · bin ({bx:+.3f}, {by:+.3f})" in text
    assert "layout 59" not in text and "layout -1" not in text
    # the heatmap: that layout's start (the scene's start point), read at its own features
    obs, _ = PickPlaceEnv(ANYWHERE).reset(options={"object": lay["object"], "bin": lay["bin"]})
    assert np.array_equal(q_obs, obs)
    assert heat.actions.title == "Q of each action · the last drawn layout's start"
    assert f"object at ({ox:.3f}, {oy:.3f})" in heat.actions.note


def test_the_scene_view_puts_a_continuous_object_in_its_nearest_cell():
    lay = drawn(2)
    snap = start_snapshot(ANYWHERE, lay)
    assert snap.object[:2] == lay["object"]  # not moved to a lattice point
    for cols in (2, 3, 6):  # characters per lattice step, as the panel's sizes give
        painting = paint_top(ANYWHERE, snap, cols, 1, start=lay["object"])
        g = painting.grid
        (r, c), = [(r, c) for r, row in enumerate(painting.cells) for c, (ch, _) in enumerate(row) if ch == glyphs.OBJECT]
        x, y = g.world(c, r)
        assert abs(x - lay["object"][0]) <= ANYWHERE.step / cols / 2 + 1e-12  # within half a cell across
        assert abs(y - lay["object"][1]) <= ANYWHERE.step / 2 + 1e-12  # a row per lattice step up


@run_async
async def test_the_pick_from_map_counts_the_drawn_episodes_by_position(tmp_path, model):
    n = 6
    app = app_on(tmp_path, model)
    async with app.run_test(size=(120, 40)) as pilot:
        screen = app.screen
        await train(pilot, n)
        await press(pilot, "f")
        view = screen.query_one(PickMapView)
        await wait_for(pilot, lambda: view.picks is not None and view.picks.episode == n, what="the map")
        picks = view.picks
        text = screen_text(app)
    headless = TrainingRun(PickPlaceEnv(ANYWHERE, model=model), RunState(LEARN, 0, AGENT))
    results = [headless.train_episode() for _ in range(n)]
    (x0, _), (y0, _), _ = ANYWHERE.ranges()
    counts: dict[tuple[int, int], list[int]] = {}
    for k, r in enumerate(results, 1):
        ox, oy = drawn(k)["object"]
        cell = (round((ox - x0) / ANYWHERE.step), round((oy - y0) / ANYWHERE.step))
        counts.setdefault(cell, [0, 0])
        counts[cell][0] += 1
        counts[cell][1] += r.success
    d = picks.density
    got = {(ix, iy): [d.counts[iy][ix], d.wins[iy][ix]] for iy in range(len(d.counts)) for ix in range(len(d.counts[0])) if d.counts[iy][ix]}
    assert got == counts and d.episodes == n
    assert len(picks.marks) == ANYWHERE.layout.checks  # the greedy policy on the check sample
    words = " ".join(text.split())
    assert f"{ANYWHERE.layout.checks} check layouts (drawn with split_seed 0" in words
    assert "success % by position" in words and f"drawn training episodes (since the dashboard opened): {n}," in words


def _marks(n: int) -> tuple[LayoutMark, ...]:
    return tuple(LayoutMark(i, (-0.3, -0.1), (-0.21, -0.1), i == 0, False, 40, 19) for i in range(n))


def test_the_density_grid_shows_each_points_share_and_count():
    counts = [[0] * 9 for _ in range(5)]
    wins = [[0] * 9 for _ in range(5)]
    counts[4][0], wins[4][0] = 3, 1  # the top-left lattice point: 1 of 3 succeeded
    counts[0][8], wins[0][8] = 1200, 1200  # bottom right: all of 1,200
    d = Density("object", -0.34, -0.14, 0.02, tuple(map(tuple, counts)), tuple(map(tuple, wins)))
    picks = PickMap(50, _marks(60), (), (60, 0), d)
    for width, height in ((68, 18), (78, 20), (116, 30)):  # the map's panel at 120x40, a page at 80x24, zoomed
        lines = [line.plain for line in draw_pickmap(ANYWHERE, picks, width, height)]
        assert all(len(line) <= width for line in lines) and len(lines) <= height
        words = " ".join(" ".join(lines).split())
        assert "60 check layouts (drawn with split_seed 0" in words and "greedy succeeds on 1 (2%), optimal on 0 (0%)" in words
        assert "1,203, 100% succeed" in words  # 1,201 of 1,203 round to 100%
        top = lines.index(next(line for line in lines if line.startswith("-.06 ")))
        assert lines[top].startswith("-.06  33   ·") and lines[top + 1].startswith("       3")  # share, then count
        bottom = lines.index(next(line for line in lines if line.startswith("-.14 ")))
        assert lines[bottom].rstrip().endswith(" 100") and lines[bottom + 1].rstrip().endswith(" 1k")
        assert "share succeeding:" in words  # the legend: no line cut off below the grid


def test_play_starts_in_a_drawn_layout_and_its_replay_verifies(tmp_path, model):
    play = PlayEpisode(ANYWHERE, 0, episodes=4)
    _, info = PickPlaceEnv(ANYWHERE).reset(seed=reset_seed(0, 5))  # what training's next episode, the 5th, draws
    assert play.drawn and play.layout == info["layout"]
    assert info["layout"]["object"] not in [lay.object for lay in model.layouts]  # not one of the check sample
    assert play.frame().layout == info["layout"]
    assert play.snapshot.object[:2] == info["layout"]["object"]  # where the draw put it, off the lattice
    while not play.done:  # down to the floor, then blocked moves to the action limit (a replay is a finished episode)
        play.step_move(2, -1)
    optimum, arm = benchmarks(ANYWHERE, LEARN, 0, AGENT, None, play.layout["index"], (play.env.model, play.layout))
    sampled = PickPlaceEnv(model=model.sibling(model_layouts(info["layout"])))
    assert optimum.actions >= sampled.lower_bound(sampled.start_obs) and arm is None
    path = save_play_replay(tmp_path, play, LEARN, 0, 0)
    replay = load_replay(path)
    assert replay.header["layout"] == -1 and replay.header["layout_at"]["object"] == list(info["layout"]["object"])
    assert verify_replay(replay).ok


def model_layouts(layout: dict):
    from uarm_tui.sim.uniform import one_layout

    return one_layout(tuple(layout["object"]), tuple(layout["bin"]), 0)


@run_async
async def test_one_action_of_a_drawn_episode_reads_the_values_at_that_layouts_features(tmp_path, model):
    """Mid-episode (``a``: one action) the heatmap reads the state after it, at the drawn layout's features."""
    from uarm_tui.learn.episode import exploring_positions, exploring_start

    app = app_on(tmp_path, model)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = app.screen
        screen.session.step_action()
        await wait_for(pilot, lambda: screen.frame.in_episode and screen.frame.chosen is not None and not screen.session.busy, what="one action")
        action, q_obs, layout = screen.frame.chosen, screen.frame.q_obs, screen.frame.scene.layout
        text = screen_text(app)
    env = PickPlaceEnv(ANYWHERE)
    start = exploring_start(0, 1, LEARN.exploring_starts, exploring_positions(env, LEARN))  # as episode 1
    env.reset(seed=reset_seed(0, 1), options=None if start is None else {"gripper": start})
    obs, *_ = env.step(action)
    assert layout == drawn(1) and np.array_equal(q_obs, obs)
    assert "drawn layout" in text  # the narrow form at 80x24
    table_line = next(line for line in text.splitlines() if "table" in line and "new" in line)
    assert "view" in table_line and "state" not in table_line, table_line  # no state repeats: it counts views


def test_the_map_takes_at_most_a_fifth_of_the_workers_time_while_training(monkeypatch):
    """A map that took 1 s waits 4 s before the next (0.5 s when cheap); forced (training
    rests) it is made at once. A fake clock: nothing is timed."""
    import types

    import uarm_tui.ui.models.session_measures as measures

    clock = [100.0]
    made = []

    def slow_map(run, density=None):
        made.append(clock[0])
        clock[0] += 1.0  # the map "takes" a second of the fake clock
        return object()

    monkeypatch.setattr(measures.time, "perf_counter", lambda: clock[0])
    monkeypatch.setattr(measures, "pick_map", slow_map)
    m = measures.Measures()
    m.env, m.run_, m.learn, m.measure_qstar = types.SimpleNamespace(scene=ANYWHERE), None, LEARN, False
    m._start_measures()
    m._refresh_map()  # the first: at once
    for step in (0.5, 1.0, 3.9):  # seconds after the first map ended
        clock[0] = 101.0 + step
        m._refresh_map()
    assert made == [100.0]  # not before 4 s (1 s of map: 20 %)
    clock[0] = 105.0
    m._refresh_map()
    clock[0] = 106.5
    m._refresh_map(force=True)
    assert made == [100.0, 105.0, 106.5]


def test_a_density_with_no_episode_yet_says_so():
    empty = tuple(tuple(0 for _ in range(9)) for _ in range(5))
    picks = PickMap(63, _marks(60), (), (60, 0), Density("object", -0.34, -0.14, 0.02, empty, empty))
    words = " ".join(" ".join(line.plain for line in draw_pickmap(ANYWHERE, picks, 78, 20)).split())
    assert "drawn training episodes (since the dashboard opened): none yet" in words and "- succeed" not in words
