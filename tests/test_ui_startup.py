"""Opening the dashboard as a new user does: the scene's name with its view, every
learner the command line accepts, and no keys lost while the first screen waits."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import threading
from pathlib import Path

from uarm_tui.learn.agents import function_learners, learner_names, tabular_learners
from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.scene_names import scene_labels
from uarm_tui.ui.screens.dialogs import LearnerPicker
from uarm_tui.ui.screens.training import TrainingScreen

from ui_helpers import run_async, screen_text, wait_for, press, settle

ROOT = Path(__file__).resolve().parents[1]
SCENE = SceneConfig()
FEATURES = dataclasses.replace(SCENE, observation="features")
LEARN = LearnConfig(min_episodes=10**6, max_episodes=10**6)


def test_a_scene_read_in_another_view_is_named_by_its_file_and_the_view(monkeypatch):
    from uarm_tui.sim.factory import load_scene

    monkeypatch.chdir(ROOT)
    deep = load_scene(ROOT / "scenes" / "deep.toml")  # the feature view, set in its file
    egocentric = dataclasses.replace(deep, observation="egocentric")
    other = dataclasses.replace(SCENE, step=0.01)
    assert scene_labels([SCENE, FEATURES, deep, egocentric, other]) == [
        "default", "default (features)", "deep", "deep (egocentric)", other.digest(),
    ]


def app_on(tmp_path: Path, scene: SceneConfig, agent: str = "qlearning", **kw) -> UarmApp:
    return UarmApp(DashboardContext(scene, LEARN, 0, agent, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", **kw))


@run_async
async def test_the_header_of_uarm_tui_agent_dqn_names_the_default_scene(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    app = app_on(tmp_path, FEATURES, "linear-q")  # what --agent dqn/linear-q opens on (linear-q: no torch to import)
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="the training screen")
        title = screen_text(app).splitlines()[0]
        assert "scene default (features)" in title and FEATURES.digest() not in screen_text(app), title


@run_async
async def test_the_learner_picker_offers_every_learner_and_switches_the_view_as_the_command_line_does(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    app = app_on(tmp_path, SCENE)
    async with app.run_test(size=(120, 40)) as pilot:
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="the training screen")
        first = app.screen
        await press(pilot, "n")
        await wait_for(pilot, lambda: isinstance(app.screen, LearnerPicker), what="the picker")
        assert app.screen.agents == learner_names()
        text = screen_text(app)
        assert all(name in text for name in learner_names()) and "dqn  (reads the features view)" in text, text
        await press(pilot, *["down"] * learner_names().index("linear-q"), "enter")
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen) and app.screen is not first, what="the features dashboard")
        second = app.screen
        assert second.ctx.scene == FEATURES and second.session.learner_name == "linear-q"
        assert "scene default (features)" in screen_text(app).splitlines()[0] and "linear-q" in screen_text(app).splitlines()[0]
        await press(pilot, "n")
        await wait_for(pilot, lambda: isinstance(app.screen, LearnerPicker), what="the picker")
        assert "qlearning  (reads the absolute view)" in screen_text(app)
        await press(pilot, *["up"] * learner_names().index("linear-q"), "enter")  # from linear-q up to qlearning
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen) and app.screen is not second, what="back to the tables")
        assert app.screen.ctx.scene == SCENE and app.screen.session.learner_name == "qlearning"
        assert "scene default ·" in screen_text(app).splitlines()[0]


@run_async
async def test_a_view_set_in_the_file_offers_only_its_learners(tmp_path):
    app = app_on(tmp_path, SCENE, view_chosen=True)
    async with app.run_test(size=(120, 40)) as pilot:
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="the training screen")
        await press(pilot, "n")
        await wait_for(pilot, lambda: isinstance(app.screen, LearnerPicker), what="the picker")
        assert app.screen.agents == tabular_learners() and not any(name in screen_text(app) for name in function_learners())


@run_async
async def test_a_space_pressed_while_the_scene_is_prepared_starts_training(tmp_path, monkeypatch):
    from uarm_tui.sim import factory
    from uarm_tui.ui.screens.preparing import PreparingScreen

    release, real = threading.Event(), factory.scene_model

    def slow(*args, **kwargs):  # the first screen waits as long as the test wants (torch, a big scene)
        release.wait(30)
        return real(*args, **kwargs)

    monkeypatch.setattr(factory, "scene_model", slow)
    app = app_on(tmp_path, SCENE)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot)
        assert isinstance(app.screen, PreparingScreen)
        await press(pilot, "space")
        await settle(pilot)
        assert "starts as soon as it is ready" in screen_text(app)
        release.set()
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="the training screen")
        screen = app.screen
        await wait_for(pilot, lambda: screen.session.progress.episodes > 0, what="an episode")
        assert screen.session.running
        await press(pilot, "space")


def test_uarm_tui_agent_dqn_does_not_import_torch_before_its_first_screen(tmp_path):
    """Torch takes seconds to import: the first screen (which says so) must come first."""
    code = (
        "import sys\n"
        "from uarm_tui.cli import main\n"
        "try:\n"
        "    rc = main(['--agent', 'dqn'])\n"
        "except SystemExit as exc:\n"
        "    rc = exc.code\n"
        "print('TORCH' if 'torch' in sys.modules else 'NO-TORCH')\n"
        "sys.exit(rc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, stdin=subprocess.DEVNULL, timeout=120)
    assert out.returncode == 2 and "needs a terminal" in out.stderr  # everything else checked, torch found
    assert out.stdout.strip() == "NO-TORCH"


@run_async
async def test_the_first_screen_of_dqn_imports_torch_off_the_event_loop(tmp_path, monkeypatch):
    from uarm_tui.learn import function_values

    threads = []
    real = function_values.require_torch
    monkeypatch.setattr(function_values, "require_torch", lambda *a: (threads.append(threading.current_thread()), real(*a))[1])
    app = app_on(tmp_path, FEATURES, "dqn")
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), timeout=60, what="the training screen")
        assert threads and threads[0] is not threading.main_thread()
