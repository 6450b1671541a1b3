"""Snapshot tests (pytest-textual-snapshot) of the training screen, the heatmap and
the replay screen, from seeded data at fixed terminal sizes.

Deterministic by construction: training is seed 0 and runs a fixed number of
episodes requested one by one (so no stop notice, no toast), it is paused
before the picture (speeds are shown only while running), and the replay is
the shipped one. Update after an intended change with
``pytest tests/test_ui_snapshots.py --snapshot-update`` and look at the SVGs.
"""

from __future__ import annotations

from pathlib import Path

from uarm_tui.learn.config import LearnConfig
from uarm_tui.replay.format import load_replay
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext

from ui_helpers import wait_for, press

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "replays" / "default-test.jsonl"
EPISODES = 1500  # past the first success (1366): the heatmap has something to show
MODEL = SceneModel(SceneConfig())  # one exact transition cache for all: same pictures, less waiting


def trained_app(tmp_path: Path) -> UarmApp:
    learn = LearnConfig(min_episodes=10**6, max_episodes=10**6)
    return UarmApp(DashboardContext(SceneConfig(), learn, 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=MODEL))


async def train_some(pilot) -> None:
    screen = pilot.app.screen
    for _ in range(EPISODES):
        screen.session.step_episode()
    await wait_for(pilot, lambda: screen.history.count == EPISODES and not screen.session.busy, what="the episodes")
    await wait_for(pilot, lambda: screen.frame is not None and screen.frame.progress.episodes == EPISODES, what="the last frame")


def test_training_screen(snap_compare, tmp_path):
    assert snap_compare(trained_app(tmp_path), terminal_size=(120, 40), run_before=train_some)


def test_training_screen_compact(snap_compare, tmp_path):
    assert snap_compare(trained_app(tmp_path), terminal_size=(80, 24), run_before=train_some)


def test_training_screen_compact_q_table_page(snap_compare, tmp_path):
    """80x24 shows one page of panels at a time: tab turns to the Q-table's."""

    async def run_before(pilot) -> None:
        await train_some(pilot)
        await press(pilot, "tab")

    assert snap_compare(trained_app(tmp_path), terminal_size=(80, 24), run_before=run_before)


def test_heatmap_best_value_per_position(snap_compare, tmp_path):
    async def run_before(pilot) -> None:
        await train_some(pilot)
        await press(pilot, "v", "z", "z", "z")  # the position view, zoomed

    assert snap_compare(trained_app(tmp_path), terminal_size=(120, 40), run_before=run_before)


def replay_at_step(size: tuple[int, int]):
    replay = load_replay(SHIPPED)
    app = UarmApp(DashboardContext(replay.scene, replay.learn, 0, replay_dir=SHIPPED.parent), replay=replay)

    async def run_before(pilot) -> None:
        await press(pilot, "end", "left", "left")  # step n-2: no animation in flight
        await wait_for(pilot, lambda: not pilot.app.screen.animating, what="still")

    return dict(app=app, terminal_size=size, run_before=run_before)


def test_replay_screen(snap_compare):
    assert snap_compare(**replay_at_step((120, 40)))


def test_replay_screen_compact(snap_compare):
    assert snap_compare(**replay_at_step((80, 24)))




def random_app(tmp_path: Path) -> UarmApp:
    from uarm_tui.sim.factory import scene_from_mapping, scene_model

    scene = scene_from_mapping({"layout": {"object": "random"}})
    learn = LearnConfig(min_episodes=10**6, max_episodes=10**6)
    return UarmApp(DashboardContext(scene, learn, 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=scene_model(scene)))


def test_pick_from_map(snap_compare, tmp_path):
    async def run_before(pilot) -> None:
        screen = pilot.app.screen
        for _ in range(600):
            screen.session.step_episode()
        await wait_for(pilot, lambda: screen.frame.progress.episodes == 600 and not screen.session.busy, what="the episodes")
        await press(pilot, "f")

    assert snap_compare(random_app(tmp_path), terminal_size=(120, 40), run_before=run_before)


def race_app(tmp_path: Path, rounds: int) -> tuple[UarmApp, object]:
    from uarm_tui.ui.screens.race import RaceScreen

    app = trained_app(tmp_path)

    async def run_before(pilot) -> None:
        # the race's own model is the shared one (the screen takes one): same pictures, its physics once
        race = RaceScreen(pilot.app.ctx, pilot.app.ctx.learn, 0, ("qlearning", "sarsa", "dyna-q"), start=False, model=MODEL)
        await pilot.app.push_screen(race)
        race.session.step_rounds(rounds)
        await wait_for(pilot, lambda: all(u is not None and u.progress.episodes == rounds for u in race.latest) and not race.session.busy, what="the rounds")  # and the race redrawn

    return app, run_before


def test_race_screen(snap_compare, tmp_path):
    app, run_before = race_app(tmp_path, 400)
    assert snap_compare(app, terminal_size=(120, 40), run_before=run_before)


def test_race_screen_compact(snap_compare, tmp_path):
    app, run_before = race_app(tmp_path, 400)
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)
