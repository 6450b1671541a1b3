"""Random layouts, learners and the race in the dashboard: the pick-from map
against a headless run, the layout in the scene view, switching learner, the
race screen against headless runs of each learner, and the Q* distance wiring."""

from __future__ import annotations

from pathlib import Path

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import load_scene, scene_from_mapping, scene_model
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.screens.dialogs import RacePicker
from uarm_tui.ui.screens.race import LaneView, RaceScreen
from uarm_tui.ui.screens.training import TrainingScreen
from uarm_tui.ui.widgets.pickmap import PickMapView
from uarm_tui.ui.widgets.scene_view import SceneView
from uarm_tui.learn.run_state import RunState

from ui_helpers import run_async, screen_text, wait_for, press, settle

ROOT = Path(__file__).resolve().parents[1]
RANDOM = scene_from_mapping({"layout": {"object": "random"}})  # the report's scene, the object anywhere below reach: 4 layouts
LEARN = LearnConfig(min_episodes=10**6, max_episodes=10**6)


@pytest.fixture(scope="module")
def model() -> SceneModel:
    return scene_model(RANDOM)


def app_on(tmp_path: Path, model: SceneModel, scene=RANDOM, learn: LearnConfig = LEARN, **kw) -> UarmApp:
    return UarmApp(DashboardContext(scene, learn, 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=model, **kw))


async def train(pilot, n: int) -> None:
    screen = pilot.app.screen
    for _ in range(n):
        screen.session.step_episode()
    await wait_for(pilot, lambda: screen.frame.progress.episodes == n and not screen.session.busy, what=f"{n} episodes")


@run_async
async def test_the_pick_from_map_is_the_headless_greedy_policy_on_every_layout(tmp_path, model):
    n = 600
    app = app_on(tmp_path, model)
    async with app.run_test(size=(120, 40)) as pilot:
        screen = app.screen
        await train(pilot, n)
        await press(pilot, "f")
        await wait_for(pilot, lambda: screen.query_one(PickMapView).picks is not None and screen.query_one(PickMapView).picks.episode == n, what="the map")
        picks = screen.query_one(PickMapView).picks
        text = screen_text(app)
        frame = screen.frame
    headless = TrainingRun(PickPlaceEnv(RANDOM, model=model), RunState(LEARN, 0))
    for _ in range(n):
        headless.train_episode()
    expected = [(r.optimum.object, r.optimum.bin, r.result.success, r.optimal) for r in headless.test_layouts()]
    assert [(m.object, m.bin, m.success, m.optimal) for m in picks.marks] == expected
    assert len(picks.marks) == len(model.layouts) > 1
    assert f"{len(expected)} layouts: greedy succeeds on {sum(e[2] for e in expected)}" in text
    assert "object positions" in text and "bin positions" in text
    # the heatmaps in random mode: the state shown carries its layout, its values are the headless table's
    from uarm_tui.ui.models.heatmap_model import POSITIONS

    positions = frame.heat.of(POSITIONS)
    assert positions.cell(positions.current).value == pytest.approx(max(headless.values.values(frame.q_obs)))


@run_async
async def test_the_scene_view_shows_the_episodes_layout(tmp_path, model):
    app = app_on(tmp_path, model)
    async with app.run_test(size=(120, 40)) as pilot:
        screen = app.screen
        await train(pilot, 3)
        frame = screen.query_one(SceneView).frame
        layout = frame.layout
        assert layout is not None and layout["index"] == screen.session.env.layout
        (ox, oy), (bx, by) = layout["object"], layout["bin"]
        assert f"layout {layout['index']}: object ({ox:+.2f}, {oy:+.2f}) · bin ({bx:+.2f}, {by:+.2f})" in screen_text(app)
        assert "bin in place" in screen_text(app) or "DISPLACED" in screen_text(app)


@run_async
async def test_switching_the_learner_asks_then_starts_an_empty_table(tmp_path):
    app = app_on(tmp_path, SceneModel(SceneConfig()), scene=SceneConfig())
    async with app.run_test(size=(120, 40)) as pilot:
        screen = app.screen
        await train(pilot, 20)
        await press(pilot, "n")
        await settle(pilot)
        from uarm_tui.learn.agents import learner_names

        await press(pilot, *["down"] * learner_names().index("sarsa"), "enter")  # the list starts at the current one, qlearning
        await settle(pilot)
        assert "unsaved learning" in screen_text(app)
        await press(pilot, "d")  # switch anyway
        await wait_for(pilot, lambda: screen.session.learner_name == "sarsa", what="the switch")
        await wait_for(pilot, lambda: screen.frame.progress.episodes == 0, what="the empty table's frame")
        assert "sarsa" in screen.query_one("#title").render().plain
        assert screen.history.count == 0
        await train(pilot, 5)
        assert screen.session.learner_name == "sarsa"


@run_async
async def test_the_race_trains_each_learner_as_a_headless_run_would(tmp_path):
    scene = SceneConfig()
    model = SceneModel(scene)
    app = app_on(tmp_path, model, scene=scene)
    rounds = 80
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot)
        await press(pilot, "c")
        await wait_for(pilot, lambda: isinstance(app.screen, RacePicker), what="the picker")
        await press(pilot, "enter")  # the default three
        await wait_for(pilot, lambda: isinstance(app.screen, RaceScreen), what="the race")
        race = app.screen
        race.session.toggle()  # it started running: pause, then a fixed number of rounds
        await wait_for(pilot, lambda: not race.session.busy, what="paused")
        done = race.latest[0].progress.episodes if race.latest[0] else 0
        race.session.step_rounds(rounds)
        await wait_for(pilot, lambda: all(u is not None and u.progress.episodes == done + rounds for u in race.latest) and not race.session.busy, what="the rounds")  # and the race redrawn
        assert race.names == ("qlearning", "sarsa", "dyna-q")
        got = {u.name: (u.progress.successes, u.progress.steps) for u in race.latest}
        text = screen_text(app)
        assert all(f"• {name}" in text for name in race.names)  # the legend, one colour each
        assert all(f"episode {done + rounds:,}" in race.query_one(f"#lane-view-{i}", LaneView).text for i in range(3))
        await press(pilot, "escape")
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="back")
    for name, (successes, steps) in got.items():
        run = TrainingRun(PickPlaceEnv(scene, model=model), RunState(LEARN, 0, name))
        for _ in range(done + rounds):
            run.run_one()
        assert (run.progress.successes, run.progress.steps) == (successes, steps), name


@run_async
async def test_the_race_picker_wants_two_to_four_learners(tmp_path):
    app = app_on(tmp_path, SceneModel(SceneConfig()), scene=SceneConfig())
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot)
        await press(pilot, "c")
        await wait_for(pilot, lambda: isinstance(app.screen, RacePicker), what="the picker")
        from uarm_tui.learn.agents import learner_names

        gap = learner_names().index("sarsa") - learner_names().index("qlearning")
        await press(pilot, "space", *["down"] * gap, "space")  # untick qlearning and sarsa: dyna-q alone
        await press(pilot, "enter")
        await settle(pilot)
        assert isinstance(app.screen, RacePicker)
        assert "tick 2 to 4 learners (1 ticked)" in screen_text(app)
        await press(pilot, "escape")
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="back")


def test_a_scene_too_large_for_qstar_says_so(tmp_path):
    from uarm_tui.ui.models.qstar_watch import STATE_LIMIT, QStarWatch

    wide = load_scene(ROOT / "scenes" / "wide.toml")
    n = PickPlaceEnv(wide).codec.n  # Q* is over states (the egocentric view has more observations)
    watch = QStarWatch.of(wide, 0.8, n, 62)
    assert n > STATE_LIMIT and not watch.ready
    assert watch.note == f"Q* not computed: up to {n:,} states here (the limit is {STATE_LIMIT:,})"


class _ZeroQStar:
    """Q* = 0 everywhere: the distance is then the largest |Q| on the greedy path."""

    def value(self, obs, action):
        return 0.0


class _Ready:
    ready, qstar, note = True, _ZeroQStar(), ""


def test_the_session_samples_the_distance_to_qstar_every_few_episodes():
    from uarm_tui.learn.qstar import follow
    from uarm_tui.ui.models.session import DISTANCE_EVERY, TrainingSession

    env = PickPlaceEnv(SceneConfig())
    session = TrainingSession(env, RunState(LEARN, 0))
    session.qstar = _Ready()
    session.qstar.qstar.start = env.start_obs
    for _ in range(3 * DISTANCE_EVERY):
        r, _ = session.run_.run_one()
        session._sample_distance(r.episode)
    assert [k for k, _ in session._distances] == [DISTANCE_EVERY, 2 * DISTANCE_EVERY, 3 * DISTANCE_EVERY]
    table = session.run_.values
    expected = max(abs(table.values(s)[a]) for s, a in follow(env, table.greedy).pairs)
    assert session._distances[-1][1] == expected


@run_async
async def test_a_replay_of_a_random_scene_starts_at_its_layout_and_steps_to_the_end(tmp_path, model):
    from uarm_tui.replay.format import load_replay, make_header, save_replay
    from uarm_tui.replay.verify import verify_replay
    from uarm_tui.ui.screens.replay import ReplayScreen

    trainer = TrainingRun(PickPlaceEnv(RANDOM, model=model), RunState(LEARN, 0))
    for _ in range(30):
        trainer.train_episode()
    k = len(model.layouts) - 1  # not the first: its object is not the scene's own
    r = trainer.test_episode(record=True, layout=k)
    header = make_header(r, scene=RANDOM, learn=LEARN, seed=0, agent="qlearning", tag="test", episode=30)
    path = save_replay(tmp_path / "random.jsonl", header, list(r.steps))
    replay = load_replay(path)
    verify_replay(replay)  # it re-creates the recorded layout
    app = UarmApp(DashboardContext(RANDOM, LEARN, 0, replay_dir=tmp_path), replay=replay)
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot)
        screen = app.screen
        assert isinstance(screen, ReplayScreen)
        start = screen.query_one(SceneView).frame
        ox, oy = model.layouts[k].object
        assert start.layout["index"] == k and start.snapshot.object[:2] == (ox, oy)
        assert (ox, oy) != (RANDOM.object.x, RANDOM.object.y)
        await press(pilot, "end")
        await wait_for(pilot, lambda: not screen.animating, what="still")
        assert screen.position == len(replay.steps)
        assert f"layout {k}: object ({ox:+.2f}, {oy:+.2f})" in screen_text(app)


def test_the_pick_from_map_numbers_layouts_from_0_as_test_layouts_does(model):
    """The map's failing-layout lines and `test --layouts` name the same layout the same way."""
    from uarm_tui.commands.greedy_test_layouts import _layout_name
    from uarm_tui.ui.models.pickmap_model import pick_map
    from uarm_tui.ui.widgets.pickmap import draw_pickmap

    trainer = TrainingRun(PickPlaceEnv(RANDOM, model=model), RunState(LEARN, 0))  # untrained: every layout fails
    picks = pick_map(trainer)
    text = "\n".join(line.plain for line in draw_pickmap(RANDOM, picks, 200, 60))
    first = trainer.test_layouts()[0]
    assert not first.result.success and _layout_name(first).startswith("layout 0:")
    ox, oy = first.optimum.object
    assert f"layout 0: object ({ox:+.2f}, {oy:+.2f})" in text


@pytest.mark.parametrize("size", [(120, 40), (80, 24)])
@run_async
async def test_the_race_picker_says_ticked_and_unticked_in_marks_not_colour(tmp_path, size):
    app = app_on(tmp_path, SceneModel(SceneConfig()), scene=SceneConfig())
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        await press(pilot, "c")
        await wait_for(pilot, lambda: isinstance(app.screen, RacePicker), what="the picker")
        from uarm_tui.learn.agents import function_learners, tabular_learners

        text = screen_text(app)
        for name in tabular_learners():  # the learners that read the default scene's view, and only those
            mark = "[x]" if name in ("qlearning", "sarsa", "dyna-q") else "[ ]"
            assert f"{mark} {name}" in text, (name, text)
        assert not any(f"] {name}" in text for name in function_learners())
        assert "▐X▌" not in text and "space: tick [x] / untick [ ]   enter: start   esc: cancel" in text
        await press(pilot, "space")  # untick the first, qlearning
        await settle(pilot)
        assert "[ ] qlearning" in screen_text(app) and app.screen.chosen() == ["sarsa", "dyna-q"]
        await press(pilot, "escape")


@run_async
async def test_the_race_builds_its_scene_model_behind_a_first_screen(tmp_path, monkeypatch):
    """A wide scene's model takes seconds: the race's own is built in a worker, never on the event loop."""
    import threading

    from uarm_tui.sim import factory as env_module
    from uarm_tui.ui.screens.preparing import PreparingScreen

    app = app_on(tmp_path, SceneModel(SceneConfig()), scene=SceneConfig())
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot)
        release, real = threading.Event(), env_module.scene_model

        def slow_env(*args, **kwargs):
            release.wait(30)
            return real(*args, **kwargs)

        monkeypatch.setattr(env_module, "scene_model", slow_env)
        await press(pilot, "c")
        await wait_for(pilot, lambda: isinstance(app.screen, RacePicker), what="the picker")
        await press(pilot, "enter")
        await wait_for(pilot, lambda: isinstance(app.screen, PreparingScreen), what="the first screen")
        assert "preparing scene default" in screen_text(app)
        monkeypatch.setattr(env_module, "scene_model", real)
        release.set()
        await wait_for(pilot, lambda: isinstance(app.screen, RaceScreen), what="the race")
        await press(pilot, "escape")
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="back")
