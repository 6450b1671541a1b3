"""The replay screen: open the shipped replay, step through it, see each step's
action, reward, rule and Q-values; open replays from the training screen."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.replay.format import load_replay
from uarm_tui.sim.config import SceneConfig
from uarm_tui.ui.app import UarmApp, run_replay
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.pace import PACES
from uarm_tui.ui.screens.dialogs import FilePicker
from uarm_tui.ui.screens.replay import ReplayScreen
from uarm_tui.ui.widgets.heatmap import Heatmap
from uarm_tui.ui.widgets.scene_view import SceneView

from ui_helpers import run_async, screen_text, wait_for, press, settle

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "replays" / "default-test.jsonl"
SIZE = (120, 40)


def replay_app(replay) -> UarmApp:
    return UarmApp(DashboardContext(replay.scene, replay.learn, 0, replay_dir=replay.path.parent), replay=replay)


@run_async
async def test_step_through_the_shipped_replay_to_its_last_step():
    replay = load_replay(SHIPPED)
    steps = replay.steps
    async with replay_app(replay).run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = pilot.app.screen
        assert isinstance(screen, ReplayScreen) and screen.position == 0
        assert f"start of {len(steps)}" in screen_text(pilot.app)
        await press(pilot, "right")
        assert screen.position == 1
        scene = screen.query_one(SceneView)
        assert scene.frame.trail and scene.frame.trail[0] == steps[0].path[0]  # the move is drawn along its path
        await wait_for(pilot, lambda: not screen.animating, what="the move's animation")
        assert scene.frame.snapshot.gripper == steps[0].gripper and scene.frame.trail == steps[0].path
        heat = screen.query_one(Heatmap)
        assert heat.data.chosen == steps[0].action and [c.value for c in heat.data.cells()] == [
            steps[0].q_values[c.key] for c in heat.data.cells()
        ]
        for _ in range(len(steps) - 1):
            await press(pilot, "right")
        await wait_for(pilot, lambda: not screen.animating, what="the last animation")
        last = steps[-1]
        assert screen.position == len(steps)
        text = screen_text(pilot.app)
        assert f"step {len(steps)} of {len(steps)}" in text
        assert f"reward    {last.reward:+g}" in text and f"rule      {last.rule} {last.rule_name}" in text
        assert f"{replay.outcome['return']:+g} so far" in text
        assert "IN THE BIN" in text  # the shipped replay is a success
        await press(pilot, "right")  # past the end: stays at the end
        assert screen.position == len(steps)
        await press(pilot, "home")
        assert screen.position == 0 and "start of" in screen_text(pilot.app)
        await press(pilot, "end")
        assert screen.position == len(steps) and not screen.animating


@run_async
async def test_play_runs_to_the_end_and_stops():
    replay = load_replay(SHIPPED)
    async with replay_app(replay).run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = pilot.app.screen
        await press(pilot, "plus", "plus", "plus", "plus")  # the fastest pace
        assert screen.pace == min(PACES)
        assert screen.position == 0
        await press(pilot, "space")
        assert screen.playing or screen.position == len(replay.steps)  # at this pace it may be done already
        await wait_for(pilot, lambda: not screen.playing, timeout=10, what="play to finish")
        assert screen.position == len(replay.steps)


@run_async
async def test_open_a_replay_from_the_training_screen(tmp_path):
    directory = tmp_path / "replays"
    directory.mkdir()
    shutil.copy(SHIPPED, directory / SHIPPED.name)
    (directory / "broken.jsonl").write_text("{not json\n")  # invalid files are left out, not fatal
    app = UarmApp(DashboardContext(SceneConfig(), LearnConfig(), 0, table_dir=tmp_path / "t", replay_dir=directory))
    async with app.run_test(size=SIZE) as pilot:
        from uarm_tui.ui.screens.training import TrainingScreen

        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="the training screen")  # after the scene's model
        training = app.screen
        await press(pilot, "o")
        await wait_for(pilot, lambda: isinstance(app.screen, FilePicker), what="the picker")
        assert [p.name for p, _ in app.screen.entries] == [SHIPPED.name]
        await press(pilot, "enter")
        await wait_for(pilot, lambda: isinstance(app.screen, ReplayScreen), what="the replay")
        await press(pilot, "end")
        assert app.screen.position == len(load_replay(SHIPPED).steps)
        await press(pilot, "escape")
        assert app.screen is training


def test_run_replay_refuses_a_bad_file_before_starting(tmp_path):
    bad = tmp_path / "cut.jsonl"
    bad.write_bytes(SHIPPED.read_bytes()[:-40])
    with pytest.raises(UarmError, match="cut.jsonl"):
        run_replay(bad)
