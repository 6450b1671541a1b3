"""Play mode: a whole episode driven by keys, to a success and to a failure,
through the same environment as training; the end compares it with the exact
optimum and the arm's greedy episode; the episode becomes a ``human`` replay."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.screens.play import PlayScreen
from uarm_tui.ui.screens.training import TrainingScreen
from uarm_tui.learn.run_state import RunState

from ui_helpers import run_async, screen_text, wait_for, save_trained, press, settle

SCENE = SceneConfig()
SIZE = (120, 40)
# the cursor starts at the gripper, clamped to the move targets: (-0.30, -0.10, 0.12)
OPTIMAL_KEYS = (
    *"ddddd", "enter",  # down onto the object: move (-0.30, -0.10, 0.02)   -1
    "e",  # engage                                                         +5
    *"uuu", "enter",  # lift: move (-0.30, -0.10, 0.08)                    -1
    "right", "right", "right", *"uu", "enter",  # over the rim: (-0.24, -0.10, 0.12)  -1
    "r",  # release into the bin                                           +10
)
INTO_THE_WALL_KEYS = (*"ddddd", "enter", "e", *"uuu", "right", "right", "right", "enter")  # carried low into the bin


@pytest.fixture(scope="module")
def model() -> SceneModel:
    return SceneModel(SCENE)


def make_app(tmp_path: Path, model: SceneModel) -> UarmApp:
    learn = LearnConfig(min_episodes=10**6, max_episodes=10**6)
    return UarmApp(DashboardContext(SCENE, learn, 0, table_dir=tmp_path / "tables", replay_dir=tmp_path / "replays", model=model))


async def play(pilot, keys) -> PlayScreen:
    app = pilot.app
    training = app.screen
    assert isinstance(training, TrainingScreen)
    await press(pilot, "p")
    await wait_for(pilot, lambda: isinstance(app.screen, PlayScreen), what="the play screen")
    screen = app.screen
    await press(pilot, *keys)
    await wait_for(pilot, lambda: screen.finished, what="the end of the episode")
    return screen


def expected_rewards(labels: list[str]) -> list[float]:
    """The rewards of the same actions taken directly in a fresh environment."""
    env = PickPlaceEnv(SCENE)
    env.reset(seed=0)
    index = {env.action_label(a): a for a in range(env.action_space.n)}
    return [float(env.step(index[label])[1]) for label in labels]


@run_async
async def test_a_played_episode_to_a_success(tmp_path, model):
    async with make_app(tmp_path, model).run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = await play(pilot, OPTIMAL_KEYS)
        p = screen.play
        labels = [r.label for r in p.records]
        assert labels == ["move (-0.30, -0.10, 0.02)", "engage", "move (-0.30, -0.10, 0.08)", "move (-0.24, -0.10, 0.12)", "disengage"]
        assert [r.reward for r in p.records] == expected_rewards(labels)  # the same physics and rules as training
        assert p.done and p.success and p.reward == sum(r.reward for r in p.records)
        assert p.records[-1].rule == 7 and p.reward == 12  # rule 7: released into the bin
        info = " ".join(screen.query_one("#play-info").text.split())
        assert "compare you: 5 actions, +12 · optimum: 5, +12 · the arm: " in info and "outcome success" in info
        assert "IN THE BIN" in screen_text(pilot.app)
        await press(pilot, "escape")
        assert isinstance(pilot.app.screen, TrainingScreen)


@run_async
async def test_a_played_episode_to_a_failure(tmp_path, model):
    async with make_app(tmp_path, model).run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = await play(pilot, INTO_THE_WALL_KEYS)
        p = screen.play
        assert p.done and not p.success and [r.label for r in p.records][-1] == "move (-0.24, -0.10, 0.08)"
        assert p.records[-1].rule_name == "bin_displaced" and p.reward == -6
        info = " ".join(screen.query_one("#play-info").text.split())
        assert "compare you: 3 actions, -6 (no success) · optimum: 5, +12" in info and "outcome failure" in info
        text = screen_text(pilot.app)
        assert "bin DISPLACED" in text and "object held" in text
        before = len(p.records)
        await press(pilot, "enter", "e")  # the episode is over: keys change nothing
        assert len(p.records) == before


@run_async
async def test_the_arm_is_the_current_greedy_policy(tmp_path, model):
    """With a table trained to the stopping rule, the arm's episode is the optimum."""
    from uarm_tui.learn.storage import load_table
    from uarm_tui.learn.run import TrainingRun
    trainer = TrainingRun(PickPlaceEnv(model=model), RunState(LearnConfig(), 0))
    for _ in trainer.episodes():
        pass
    path = save_trained(tmp_path, trainer)
    ctx = DashboardContext(SCENE, LearnConfig(), 0, loaded=load_table(path, SCENE), table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=model)
    async with UarmApp(ctx).run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = await play(pilot, INTO_THE_WALL_KEYS)
        assert screen.result_line.endswith("optimum: 5, +12 · the arm: 5, +12")


@run_async
async def test_a_played_episode_is_saved_as_a_human_replay_that_verifies(tmp_path, model):
    from uarm_tui.replay.format import load_replay
    from uarm_tui.replay.verify import verify_replay

    async with make_app(tmp_path, model).run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = await play(pilot, OPTIMAL_KEYS)
        assert screen.saved is not None, screen.note
    header = json.loads(screen.saved.read_text().splitlines()[0])
    assert header["agent"] == "human" and header["tag"] == "play"
    replay = load_replay(screen.saved)
    assert [s.label for s in replay.steps] == [r.label for r in screen.play.records]
    result = verify_replay(replay)
    assert result.ok, result.summary()


def test_play_in_a_random_scene_is_scored_against_its_own_layout():
    """With random layouts the played episode starts from the layout its seed draws,
    and the optimum it is compared with is that layout's (not the first one's)."""
    from uarm_tui.learn.solver import solve
    from uarm_tui.sim.factory import scene_from_mapping
    from uarm_tui.ui.models.play import PlayEpisode, benchmarks

    scene = scene_from_mapping({"layout": {"object": "random"}})
    seeds = {PlayEpisode(scene, seed).layout["index"]: seed for seed in range(40)}
    assert len(seeds) > 1  # the seed decides the layout
    for k, seed in seeds.items():
        play = PlayEpisode(scene, seed)
        optimum, _ = benchmarks(scene, LearnConfig(), seed, "qlearning", None, play.layout["index"])
        expected = solve(PickPlaceEnv(scene), layout=k)
        assert (optimum.actions, optimum.reward) == (expected.least_actions, expected.best_return)
        assert play.result().layout == k


@run_async
async def test_a_persons_replay_shows_no_q_values_not_a_grid_of_zeros(tmp_path, model):
    from uarm_tui.replay.format import load_replay
    from uarm_tui.ui.screens.replay import ReplayScreen
    from uarm_tui.ui.widgets.heatmap import Heatmap

    async with make_app(tmp_path, model).run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = await play(pilot, OPTIMAL_KEYS)
        assert screen.saved is not None, screen.note
    replay = load_replay(screen.saved)
    app = UarmApp(DashboardContext(replay.scene, replay.learn, 0, replay_dir=screen.saved.parent), replay=replay)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "right")
        assert isinstance(app.screen, ReplayScreen)
        data = app.screen.heatmap_data()
        assert data.value_range() is None and data.best is None and data.chosen == replay.steps[0].action
        heat = app.screen.query_one(Heatmap).text
        assert "no Q-values" in screen_text(app) and "0.00" not in heat, heat
