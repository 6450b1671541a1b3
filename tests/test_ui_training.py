"""The training screen driven through App.run_test() and Pilot: training moves the
numbers and charts, stepping runs one action, the heatmap shows a known table,
saving/loading use saved tables, quitting asks before losing learning."""

from __future__ import annotations

from pathlib import Path

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.storage import LoadedTable, load_table
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.heatmap_model import ACTIONS, POSITIONS
from uarm_tui.ui.screens.dialogs import ConfirmDiscard, FilePicker
from uarm_tui.ui.screens.training import TrainingScreen
from uarm_tui.ui.widgets.chart import EpisodeChart
from uarm_tui.ui.widgets.heatmap import Heatmap
from uarm_tui.ui.widgets.metrics import MetricsPanel
from uarm_tui.ui.widgets.scene_view import SceneView
from uarm_tui.learn.run_state import RunState

from ui_helpers import run_async, screen_text, wait_for, save_trained, press, settle, worker_waits

SCENE = SceneConfig()
SIZE = (120, 40)


@pytest.fixture(scope="module")
def model() -> SceneModel:
    return SceneModel(SCENE)


def make_app(tmp_path: Path, model: SceneModel, learn: LearnConfig = LearnConfig(), loaded=None) -> UarmApp:
    return UarmApp(DashboardContext(SCENE, learn, 0, loaded=loaded, table_dir=tmp_path / "tables", replay_dir=tmp_path / "replays", model=model))


def training(app: UarmApp) -> TrainingScreen:
    screen = app.screen
    assert isinstance(screen, TrainingScreen)
    return screen


@run_async
async def test_training_moves_the_episode_count_and_the_charts(tmp_path, model):
    app = make_app(tmp_path, model, LearnConfig(min_episodes=400, max_episodes=400))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        reward = screen.query_one("#reward-chart", EpisodeChart)
        assert "(no episodes yet)" in reward.text and "episode   0 /" in screen.query_one(MetricsPanel).text
        await press(pilot, "space")
        await wait_for(pilot, lambda: not screen.session.running and screen.history.count == 400, what="400 episodes")
        assert screen.session.progress.episodes == 400
        assert len(reward.values) == 400 and reward.episodes[-1] == 400
        assert "ep 400" in reward.text and "episode   400 / 400" in screen.query_one(MetricsPanel).text
        # the charts show what the same training gives headless (seed 0, same settings)
        from uarm_tui.learn.run import TrainingRun
        from uarm_tui.sim.env import PickPlaceEnv

        headless = list(TrainingRun(PickPlaceEnv(model=model), RunState(LearnConfig(min_episodes=400, max_episodes=400), 0)).episodes())
        assert list(reward.values) == [r.reward for r in headless]
        assert list(screen.query_one("#actions-chart", EpisodeChart).values) == [r.actions for r in headless]
        last100 = sum(r.success for r in headless[-100:]) / 100
        assert screen.query_one("#success-chart", EpisodeChart).values[-1] == pytest.approx(last100)
        assert "max_episodes (400) reached" in screen.note
        text = screen_text(app)
        assert "PAUSED" in text and "last 500 episodes" in text.lower()


@run_async
async def test_pause_then_step_one_action(tmp_path, model):
    app = make_app(tmp_path, model, LearnConfig(min_episodes=10**6, max_episodes=10**6))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await press(pilot, "space")
        await wait_for(pilot, lambda: screen.history.count > 0, what="some episodes")
        await press(pilot, "space")
        await wait_for(pilot, lambda: not screen.session.running, what="pause")  # and the batch under way ended
        episodes, generation = screen.session.progress.episodes, screen.session.generation
        await press(pilot, "a")
        await wait_for(pilot, lambda: screen.session.generation == generation + 1, what="one action")
        assert worker_waits(screen.session) and screen.session.generation == generation + 1  # exactly one, then it waits
        assert screen.session.progress.episodes in (episodes, episodes + 1)  # +1 only if that action ended it
        assert screen.frame is not None and screen.frame.in_episode
        assert f"episode {episodes + 1:,}, step 1:" in screen.query_one(SceneView).text


@run_async
async def test_heatmap_reflects_a_known_table(tmp_path, model):
    from uarm_tui.sim.env import PickPlaceEnv

    env = PickPlaceEnv(model=model)
    lat, codec = env.lattice, env.codec
    table = QTable(codec.n, lat.n_actions)
    row = table.row(env.start_obs)
    target = lat.move_action(1, 1, 1)  # just above the object's base
    row[target] = 3.5
    row[lat.engage] = -2.25
    row[lat.move_action(5, 2, 6)] = -9.75
    elsewhere = lat.cell(3, 2, 4)
    table.row(codec.encode(codec.decode(env.start_obs)._replace(gripper=elsewhere)))[7] = 8.125
    loaded = LoadedTable(manifest={"progress": {"episodes": 3, "successes": 0, "steps": 9, "first_success": None, "first_optimal": None}, "stop_reason": None, "agent": "qlearning", "seed": 0}, path=tmp_path / "hand.npz", scene=SCENE, learn=LearnConfig(), values=table)
    app = make_app(tmp_path, model, loaded=loaded)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        heat = screen.query_one(Heatmap)
        assert heat.data.view == ACTIONS and heat.data.best == target
        assert heat.data.cell(target).value == 3.5 and heat.data.cell(lat.engage).value == -2.25
        text = heat.text
        assert "*3.50" in text.replace(" ", "") and "-9.75" in text and "-2.25" in text
        assert heat.cursor == target and "Q = 3.5" in screen.query_one("#cursor").render().plain
        await press(pilot, "right")  # the cursor moves to the next target along x
        assert heat.cursor == lat.move_action(2, 1, 1)
        assert str(screen.query_one("#cursor").render()) == "cursor: move (-0.28, -0.10, 0.02)  Q = 0"
        await press(pilot, "v")
        assert heat.data.view == POSITIONS and heat.data.best == elsewhere
        assert heat.data.cell(elsewhere).value == 8.125 and heat.data.cell(env.codec.decode(env.start_obs).gripper).value == 3.5
        assert heat.data.cell(lat.cell(0, 0, 0)).value is None
        assert "*8.1" in heat.text.replace(" ", "")  # as many digits as the cell width allows


@run_async
async def test_save_writes_a_new_table_and_load_brings_it_back(tmp_path, model):
    app = make_app(tmp_path, model, LearnConfig(min_episodes=50, max_episodes=50))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await press(pilot, "space")
        await wait_for(pilot, lambda: not screen.session.running and screen.history.count == 50, what="50 episodes")
        trained = screen.session.run_.values.copy()
        await press(pilot, "s")
        saved = tmp_path / "tables" / "dashboard-seed0-ep00050.npz"
        await wait_for(pilot, lambda: saved.exists() and not screen.session.unsaved, what="the save")
        assert load_table(saved, SCENE).values == trained
        await press(pilot, "s")  # a second save never overwrites the first
        await wait_for(pilot, lambda: (tmp_path / "tables" / "dashboard-seed0-ep00050-2.npz").exists(), what="second save")
        await press(pilot, "r")  # saved: no question asked
        await wait_for(pilot, lambda: len(screen.session.run_.values) == 0, what="reset")
        await press(pilot, "l")
        await wait_for(pilot, lambda: isinstance(app.screen, FilePicker), what="the picker")
        await press(pilot, "enter")
        await wait_for(pilot, lambda: screen.session.progress.episodes == 50, what="the load")
        assert screen.session.run_.values == trained and not screen.session.unsaved


@run_async
async def test_quit_asks_when_learning_is_unsaved(tmp_path, model):
    app = make_app(tmp_path, model)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await press(pilot, "e")
        await wait_for(pilot, lambda: screen.history.count == 1, what="one episode")
        await press(pilot, "ctrl+q")  # Textual's own quit key asks too
        await wait_for(pilot, lambda: isinstance(app.screen, ConfirmDiscard), what="the question")
        assert "unsaved learning" in screen_text(app)
        await press(pilot, "escape")  # cancel: still here, still training-ready
        await wait_for(pilot, lambda: app.screen is screen, what="back")
        await press(pilot, "q")
        await wait_for(pilot, lambda: isinstance(app.screen, ConfirmDiscard), what="the question again")
        await press(pilot, "s")  # save first, then quit
        await wait_for(pilot, lambda: app.return_code is not None or not app.is_running, what="exit")
    saved = list((tmp_path / "tables").glob("*.npz"))
    assert [p.name for p in saved] == ["dashboard-seed0-ep00001.npz"]


@run_async
async def test_quit_without_unsaved_learning_just_quits(tmp_path, model):
    app = make_app(tmp_path, model)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "q")
        await wait_for(pilot, lambda: not app.is_running, what="exit")


@run_async
async def test_compact_layout_at_80x24_still_draws_everything(tmp_path, model):
    app = make_app(tmp_path, model, LearnConfig(min_episodes=30, max_episodes=30))
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot)
        screen = training(app)
        assert screen.has_class("-compact")
        await press(pilot, "space")
        await wait_for(pilot, lambda: screen.history.count == 30, what="30 episodes")
        text = screen_text(app)  # one page of panels at a time, tab shows the next
        for words in ("top view", "side view", "episode", "space run", "tab ▸ Q-table"):
            assert words in text, words
        await press(pilot, "tab")
        assert "Q of each action" in screen_text(app) and "tab ▸ charts" in screen_text(app)
        await press(pilot, "tab")
        assert "reward per episode" in screen_text(app)
        await press(pilot, "tab")
        await press(pilot, "z", "z", "z")  # zoom the Q-table panel
        assert screen.maximized is not None and screen.maximized.id == "heat-panel"
        await press(pilot, "z", "z")
        assert screen.maximized is None


@run_async
async def test_palette_lists_the_screen_keys(tmp_path, model):
    app = make_app(tmp_path, model)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        titles = [c.title for c in app.get_system_commands(app.screen)]
        for want in ("Start or pause training", "Run one action of the current episode", "Save the table to saved_tables/ under a new name"):
            assert want in titles
        help_texts = [c.help for c in app.get_system_commands(app.screen)]
        assert "key: space" in help_texts
        screen = training(app)
        toggle = next(c for c in app.get_system_commands(screen) if c.title == "Start or pause training")
        await toggle.callback()  # what choosing it in the palette does
        assert screen.session.running
        await toggle.callback()
        assert not screen.session.running



@run_async
async def test_animated_mode_draws_each_move_along_its_path(tmp_path, model):
    app = make_app(tmp_path, model, LearnConfig(min_episodes=10**6, max_episodes=10**6))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        scene = screen.query_one(SceneView)
        shown = []
        original = scene.show
        scene.show = lambda frame: (shown.append(frame), original(frame))
        await press(pilot, "m")
        assert "animated" in screen.query_one(MetricsPanel).text
        moves_before = len(shown)
        for _ in range(3):  # three actions, at least one of them a move (an engage has no path)
            generation = screen.session.generation
            await press(pilot, "a")
            await wait_for(pilot, lambda: screen.session.generation == generation + 1, what="an animated action")  # and its move drawn
        trails = [f.trail for f in shown[moves_before:] if f.trail]
        assert trails, "no move was drawn"
        growing = [t for t in trails if any(len(t) < len(u) and u[: len(t)] == t for u in trails)]
        assert growing, "moves jumped straight to their end"  # a trail that is a prefix of a longer one


def metrics_row(screen: TrainingScreen, label: str) -> str:
    """One labelled row of the metrics panel, with the lines it wrapped onto."""
    lines = screen.query_one(MetricsPanel).text.splitlines()
    start = next(i for i, l in enumerate(lines) if l.startswith(label))
    rest = [l for l in lines[start + 1 :]]
    more = next((i for i, l in enumerate(rest) if not l.startswith(" ")), len(rest))
    return " ".join([lines[start]] + rest[:more])


@run_async
async def test_the_table_line_names_a_new_table_without_calling_it_empty(tmp_path, model):
    app = make_app(tmp_path, model)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await press(pilot, "e", "e", "e")
        await wait_for(pilot, lambda: screen.history.count == 3 and not screen.session.busy, what="3 episodes")
        line = metrics_row(screen, "table")
        states = len(screen.session.run_.values)
        assert states > 0 and "empty" not in line
        assert line.split() == ["table", "new", f"{states:,}", "states", "unsaved"]
        await press(pilot, "s")
        await wait_for(pilot, lambda: not screen.session.unsaved, what="the save")
        line = metrics_row(screen, "table")
        assert line.split() == ["table", "dashboard-seed0-ep00003.npz", f"{states:,}", "states", "saved"]


@run_async
async def test_a_table_saved_by_save_first_is_in_the_list_that_opens_next(tmp_path, model):
    app = make_app(tmp_path, model)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await press(pilot, "e")
        await wait_for(pilot, lambda: screen.history.count == 1 and not screen.session.busy, what="one episode")
        await press(pilot, "l")
        await wait_for(pilot, lambda: isinstance(app.screen, ConfirmDiscard), what="the question")
        await press(pilot, "s")  # save first, then the list
        await wait_for(pilot, lambda: isinstance(app.screen, FilePicker), what="the list")
        assert [p.name for p, _ in app.screen.entries] == ["dashboard-seed0-ep00001.npz"]
        assert "dashboard-seed0-ep00001.npz" in screen_text(app)


def _trained_table_with_csv(tmp_path: Path, model: SceneModel, episodes: int, name: str = "run") -> tuple[Path, list]:
    """A table trained headless, saved with its episode CSV as ``train`` leaves them."""
    from uarm_tui.learn.episode_log import CSV_HEADER, csv_row
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.atomic import ensure_dir

    learn = LearnConfig(min_episodes=10**6, max_episodes=10**6)
    trainer = TrainingRun(PickPlaceEnv(model=model), RunState(learn, 0))
    results = [trainer.train_episode() for _ in range(episodes)]
    saved = save_trained(ensure_dir(tmp_path / "tables"), trainer, results)
    path = saved.with_name(f"{name}.npz")
    for suffix in (".npz", ".episodes.csv", ".log"):  # under the name the test asks for
        saved.with_name(saved.stem + suffix).rename(path.with_name(name + suffix))
    assert path.with_name(f"{name}.episodes.csv").read_text() == CSV_HEADER + "".join(csv_row(r) for r in results)
    return path, results


@run_async
async def test_a_loaded_table_shows_its_history_in_the_charts(tmp_path, model):
    path, results = _trained_table_with_csv(tmp_path, model, 120)
    app = make_app(tmp_path, model, LearnConfig(min_episodes=10**6, max_episodes=10**6), loaded=load_table(path, SCENE))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        reward = screen.query_one("#reward-chart", EpisodeChart)
        await wait_for(pilot, lambda: len(reward.values) == 120, what="the history at start")
        assert list(reward.values) == [r.reward for r in results] and list(reward.episodes) == list(range(1, 121))
        assert list(screen.query_one("#actions-chart", EpisodeChart).values) == [r.actions for r in results]
        assert screen.history.successes == sum(r.success for r in results)
        await press(pilot, "e")  # training goes on after the history
        await wait_for(pilot, lambda: screen.history.count == 121, what="one more episode")
        assert reward.episodes[-1] == 121
        await press(pilot, "r")  # the episode since the load is unsaved: it asks
        await wait_for(pilot, lambda: isinstance(app.screen, ConfirmDiscard), what="the question")
        await press(pilot, "d")
        await wait_for(pilot, lambda: screen.history.count == 0 and screen.frame.table_rows == 0, what="reset")
        await press(pilot, "l")  # loading it from the list brings the history back too
        await wait_for(pilot, lambda: isinstance(app.screen, FilePicker), what="the list")
        await press(pilot, "enter")
        await wait_for(pilot, lambda: screen.history.count == 120, what="the loaded history")
        await wait_for(pilot, lambda: len(reward.values) == 120, what="the charts")
        assert list(reward.values) == [r.reward for r in results]


@run_async
async def test_a_damaged_history_is_skipped_and_the_table_still_loads(tmp_path, model):
    path, _ = _trained_table_with_csv(tmp_path, model, 30)
    csv = path.with_name("run.episodes.csv")
    csv.write_text(csv.read_text().replace("\n7,", "\nseven,", 1))
    app = make_app(tmp_path, model, loaded=load_table(path, SCENE))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await wait_for(pilot, lambda: any("history not shown" in n.message for n in app._notifications), what="the note")
        assert screen.history.count == 0 and screen.session.progress.episodes == 30


# --- issue 20: what a new user sees -----------------------------------------------------


async def one_episode(pilot, screen: TrainingScreen) -> None:
    await press(pilot, "e")
    await wait_for(pilot, lambda: screen.history.count == 1 and not screen.session.busy, what="one episode")

ROOT_SCENES = Path(__file__).resolve().parents[1] / "scenes"


@pytest.fixture(scope="module")
def wide_model() -> SceneModel:
    from uarm_tui.sim.factory import load_scene, scene_model

    return scene_model(load_scene(ROOT_SCENES / "wide.toml"))


def wide_app(tmp_path: Path, wide_model: SceneModel, **kw) -> UarmApp:
    scene = wide_model.scene
    return UarmApp(DashboardContext(scene, LearnConfig(min_episodes=10**6, max_episodes=10**6), 0, table_dir=tmp_path / "tables", replay_dir=tmp_path / "replays", model=wide_model, **kw))


@pytest.mark.parametrize("size", [(120, 40), (80, 24)])
@run_async
async def test_before_the_first_episode_the_scene_and_the_heatmap_show_the_same_layout(tmp_path, wide_model, size):
    app = wide_app(tmp_path, wide_model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        screen = training(app)
        await wait_for(pilot, lambda: screen.frame.picks is not None, what="the worker's first frame")
        first = screen.session.env.layouts[0]
        (ox, oy), (bx, by) = first["object"], first["bin"]
        assert (ox, oy) != (wide_model.scene.object.x, wide_model.scene.object.y)  # the scene file's base object is not layout 0's
        scene = screen.query_one(SceneView).frame
        assert scene.layout is not None and scene.layout["index"] == 0
        assert scene.snapshot.object[:2] == pytest.approx((ox, oy)) and scene.snapshot.bin[:2] == pytest.approx((bx, by))
        assert screen.heatmap_data().title.endswith("· layout 0's start")
        assert screen.frame.q_obs == screen.session.env.observe(screen.session.env.layout_start_obs(0))
        text = screen_text(app)
        assert "layout 0" in text and "layout 1" not in text  # numbered from 0, as `solve --layouts`


class _ZeroQStar:
    """Q* = 0 everywhere: the distance is then the largest |Q| on the greedy path."""

    def __init__(self, start: int) -> None:
        self.start = start

    def value(self, obs, action):
        return 0.0


class _SlowWatch:
    """A Q* watch that finishes when the test says so."""

    def __init__(self, start: int) -> None:
        import threading

        self.release, self.start = threading.Event(), start
        self.qstar, self.attempted, self.note = None, True, "Q* is being computed"

    @property
    def ready(self) -> bool:
        return self.qstar is not None

    def compute(self):
        self.release.wait(30)
        self.qstar = _ZeroQStar(self.start)
        return self


@run_async
async def test_the_distance_to_qstar_is_charted_once_qstar_is_ready_even_when_paused(tmp_path, model, monkeypatch):
    from uarm_tui.learn.qstar import follow
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.ui.models import qstar_watch

    watch = _SlowWatch(PickPlaceEnv(model=model).start_obs)
    monkeypatch.setattr(qstar_watch.QStarWatch, "of", classmethod(lambda cls, *a: watch))
    app = UarmApp(DashboardContext(SCENE, LearnConfig(min_episodes=10**6, max_episodes=10**6), 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=model, measure_qstar=True))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        for _ in range(23):
            screen.session.step_episode()
        await wait_for(pilot, lambda: screen.frame.progress.episodes == 23 and not screen.session.busy, what="23 episodes")
        chart = screen.query_one("#distance-chart", EpisodeChart)
        assert "Q* is being computed" in chart.text
        watch.release.set()  # Q* is ready now, training stays paused
        await wait_for(pilot, lambda: "one measurement" in chart.text, what="the distance")
        table = screen.session.run_.values
        env = screen.session.env
        expected = max(abs(table.values(s)[a]) for s, a in follow(env, table.greedy).pairs)
        words = " ".join(chart.text.split())
        assert f"{expected:.2f} at ep 23, the one measurement so far" in words, words  # one point: said, not drawn
        assert "no episodes yet" not in screen_text(app)
        for _ in range(7):  # to episode 30: the next measurement, and a chart of two
            screen.session.step_episode()
        await wait_for(pilot, lambda: len(chart.values) == 2, what="the second distance")
        assert list(chart.episodes) == [23, 30] and chart.values[0] == pytest.approx(expected)
        assert "ep 23" in chart.text and "ep 30" in chart.text


def test_a_distance_of_zero_is_drawn_as_zero_not_as_full_bars():
    from uarm_tui.ui.widgets.chart import draw_chart
    from uarm_tui.ui.widgets.multichart import draw_multichart

    lines = [line.plain for line in draw_chart("distance to Q*", list(range(10, 510, 10)), [0.0] * 50, 40, 6, lo=0)]
    plot = [line.split("┤", 1)[1] for line in lines[1:-1]]
    assert all(not row.strip() for row in plot), lines  # no bar: zero
    assert lines[-2].lstrip().startswith("0┤") and "last 0" in lines[0]  # the floor is labelled 0
    almost = [line.plain for line in draw_chart("distance to Q*", list(range(10, 510, 10)), [3e-13] * 50, 40, 6, lo=0)]
    assert all(not line.split("┤", 1)[1].strip() for line in almost[1:-1]), almost  # float noise is zero too
    assert "0.00┤" not in "\n".join(almost)  # never full bars under a 0.00 label
    race = [line.plain for line in draw_multichart("max |Q-Q*|", [("a", [10, 20], [0.0, 0.0])], 40, 8, lo=0)]
    dots = [i for i, line in enumerate(race) if "•" in line and "┤" in line]
    assert dots and race[dots[0]].lstrip().startswith("0┤")  # the race's dots sit on the 0 floor


OTHER_SCENE_TOML = '[scene.layout]\nobject = "random"\n'  # a small scene of its own (4 layouts), named "other"


def _table_of_other_scene(tmp_path: Path, episodes: int = 5) -> tuple[Path, SceneConfig]:
    """``tmp_path/scenes/other.toml`` and a table of its scene in ``tmp_path/tables``."""
    from uarm_tui.atomic import ensure_dir
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.sim.factory import load_scene, scene_model

    scene_file = ensure_dir(tmp_path / "scenes") / "other.toml"
    scene_file.write_text(OTHER_SCENE_TOML)
    scene = load_scene(scene_file)
    trainer = TrainingRun(PickPlaceEnv(model=scene_model(scene)), RunState(LearnConfig(min_episodes=10**6, max_episodes=10**6), 0))
    for _ in range(episodes):
        trainer.train_episode()
    return save_trained(ensure_dir(tmp_path / "tables"), trainer), scene


@pytest.mark.parametrize("size", [(120, 40), (80, 24)])
@run_async
async def test_the_header_names_the_scene_file_not_its_hash(tmp_path, wide_model, size, monkeypatch):
    monkeypatch.chdir(Path(__file__).resolve().parents[1])  # scenes/ is where names are found
    app = wide_app(tmp_path, wide_model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        title = screen_text(app).splitlines()[0]
        assert "scene wide" in title and wide_model.scene.digest() not in screen_text(app)


@run_async
async def test_the_load_dialog_names_each_tables_scene_and_opens_another_scenes_table_with_it(tmp_path, model, monkeypatch):
    monkeypatch.chdir(tmp_path)
    other_table, other_scene = _table_of_other_scene(tmp_path)
    app = make_app(tmp_path, model)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await one_episode(pilot, screen)
        await press(pilot, "s")
        await wait_for(pilot, lambda: not screen.session.unsaved, what="the save")
        await press(pilot, "l")
        await wait_for(pilot, lambda: isinstance(app.screen, FilePicker), what="the list")
        text = screen_text(app)
        names = [p.name for p, _ in app.screen.entries]
        assert names == ["dashboard-seed0-ep00001.npz", other_table.name]  # this scene's first
        about = dict((p.name, a) for p, a in app.screen.entries)
        assert about["dashboard-seed0-ep00001.npz"].startswith("scene default · 1 episode, seed 0")
        assert about[other_table.name].startswith("scene other · 5 episodes") and "opens with scene other" in about[other_table.name]
        assert "scene other" in text and other_scene.digest() not in text and SCENE.digest() not in text
        await press(pilot, "down", "enter")  # the other scene's table: it asks
        from uarm_tui.ui.screens.dialogs import Choice

        await wait_for(pilot, lambda: isinstance(app.screen, Choice), what="the offer")
        text = screen_text(app)
        assert "made for scene other" in text and "Open with scene other (o)" in text and "Cancel (esc)" in text
        await press(pilot, "o")
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen) and app.screen is not screen, what="the other scene's dashboard")
        other = training(app)
        await wait_for(pilot, lambda: other.frame.progress.episodes == 5, what="its table")
        assert other.ctx.scene.digest() == other_scene.digest() and other.table_name == other_table.name
        assert "scene other" in screen_text(app).splitlines()[0]
        assert other.session.run_.values == load_table(other_table).values


@run_async
async def test_the_palette_has_one_quit_and_the_footer_lists_the_pace_keys(tmp_path, model):
    app = make_app(tmp_path, model)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        titles = [c.title for c in app.get_system_commands(app.screen)]
        assert len([t for t in titles if t.lower().startswith("quit")]) == 1, titles
        assert "Keys" not in titles and "Every key of this screen, with what it does" in titles
        for size in ((120, 40), (80, 24)):
            await pilot.resize_terminal(*size)
            await settle(pilot)
            keys = "\n".join(screen_text(app).splitlines()[-3:])
            assert "-/+ pace" in keys and "? keys" in keys and "q quit" in keys, (size, keys)


@pytest.mark.parametrize("size", [(120, 40), (80, 24)])
@run_async
async def test_question_mark_lists_every_key_of_the_screen(tmp_path, model, size):
    from uarm_tui.ui.screens.dialogs import HelpScreen

    app = make_app(tmp_path, model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        screen = training(app)
        await press(pilot, "question_mark")
        await wait_for(pilot, lambda: isinstance(app.screen, HelpScreen), what="the help")
        help_ = app.screen
        listed = dict(help_.keys)
        for b in TrainingScreen.BINDINGS:  # every key of the screen, in its own words
            what = b.tooltip or b.description
            assert what[0].upper() + what[1:] in listed.values(), what
        assert listed["-"].startswith("Animated mode: slower") and listed["+ / ="].startswith("Animated mode: faster")
        assert listed["← / shift+←"] == "Cursor left"  # the focused heatmap's keys too
        assert "^p" in listed and "^q" in listed
        text = screen_text(app)
        assert "Keys of the training screen" in text and "Start or pause training" in text and "escape or ?: close" in text
        scroller = help_.query_one("#help-keys")
        if size == (80, 24):  # the list is longer than the box: the hint says so, then follows the scrolling
            assert scroller.max_scroll_y > 0 and "↓ more keys below (arrows scroll)" in text, text
            scroller.scroll_end(animate=False)
            await settle(pilot)
            assert "↑ more keys above" in screen_text(app)
        else:
            assert scroller.max_scroll_y == 0 and "more keys" not in text
        await press(pilot, "escape")
        await wait_for(pilot, lambda: app.screen is screen, what="back")


@pytest.mark.parametrize("size", [(60, 15), (70, 20)])
@run_async
async def test_the_quit_dialog_fits_a_small_terminal(tmp_path, model, size):
    app = make_app(tmp_path, model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        screen = training(app)
        await one_episode(pilot, screen)
        await press(pilot, "q")
        await wait_for(pilot, lambda: isinstance(app.screen, ConfirmDiscard), what="the question")
        text = screen_text(app)
        for button in ("Save first (s)", "Quit without saving (d)", "Cancel (esc)"):
            assert button in text, (button, text)


@pytest.mark.parametrize("size", [(60, 15), (70, 20), (100, 23)])
@run_async
async def test_a_terminal_below_80x24_says_the_size_needed(tmp_path, model, size):
    app = make_app(tmp_path, model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        w, h = size
        assert f"the dashboard needs 80x24 (this is {w}x{h}): panels hidden" in screen_text(app)
        await pilot.resize_terminal(80, 24)
        await settle(pilot)
        assert "dashboard needs" not in screen_text(app)  # large enough now: the note goes


def _rows_without_notices(lines: list[str]) -> list[str]:
    """The screen's rows but those of notices (a toast's rows start with its bar)."""
    return [line for line in lines if not line.startswith("▌")]


@pytest.mark.parametrize("size", [(120, 40), (80, 24)])
@run_async
async def test_notifications_hide_neither_the_title_nor_the_keys_nor_the_panels_borders(tmp_path, model, size):
    app = make_app(tmp_path, model)
    async with app.run_test(size=size, notifications=True) as pilot:
        await settle(pilot)
        screen = training(app)
        await one_episode(pilot, screen)
        before = screen_text(app).splitlines()
        await press(pilot, "s")
        await wait_for(pilot, lambda: not screen.session.unsaved, what="the save")  # and its notice shown
        after = screen_text(app).splitlines()
        assert after[0] == before[0] and "uarm-tui · training" in after[0]  # the title, whole
        notice = [line for line in after if line.startswith("▌")]
        assert notice and after[1] == notice[0] and "table saved: dashboard-seed0-ep00001.npz" in " ".join(notice)  # under it
        rest = _rows_without_notices(after)
        assert rest[-2:] == before[-2:]  # the keys
        assert rest[1] == before[1] and rest[1].startswith("─") or rest[1].startswith("╭")  # the panels' top border, whole
        half = size[0] // 2
        status = [line[:half].rstrip() for line in before if "gripper (" in line or "episode 1:" in line]
        assert len(status) == 2 and all(any(line.startswith(s) for line in after) for s in status)  # the scene's status lines
        metrics = [line for line in before if "episode " in line and "/ 10,000" in line]
        assert metrics and metrics[0] in after  # the metrics too


@run_async
async def test_a_long_notice_at_80x24_shows_every_line_of_its_advice(tmp_path, model):
    app = make_app(tmp_path, model, LearnConfig(actors=2))
    async with app.run_test(size=(80, 24), notifications=True) as pilot:
        await settle(pilot)
        before = screen_text(app).splitlines()
        await press(pilot, "m")  # and its notice shown
        after = screen_text(app).splitlines()
        notice = " ".join(line.removeprefix("▌").strip() for line in after if line.startswith("▌"))
        message = next(n.message for n in app._notifications)
        assert notice == message and "--actors 1 to watch" in notice, (notice, message)  # every word, nothing cut
        assert after[0] == before[0]  # the title is not covered
        assert _rows_without_notices(after)[-2:] == before[-2:]


def _big_table(tmp_path: Path, model: SceneModel, rows: int = 100_000) -> Path:
    """A table whose episode CSV has ``rows`` rows (made up: only its length matters here)."""
    import dataclasses as dc

    from uarm_tui.atomic import ensure_dir
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.session_history import SessionHistory
    from uarm_tui.learn.run_state import Progress
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.ui.models.table_files import save_new_table

    @dc.dataclass
    class Row:
        episode: int
        success: bool
        reward: float
        actions: int
        explorations: int = 1
        epsilon: float = 0.1
        rule: int = 8
        truncated: bool = False

    env = PickPlaceEnv(model=model)
    run = TrainingRun(env, RunState(LearnConfig(min_episodes=10**6, max_episodes=10**6), 0, values=QTable(env.codec.n, env.lattice.n_actions),
                                    progress=Progress(episodes=rows, successes=0, steps=5 * rows)))
    files = SessionHistory()
    for k in range(1, rows + 1):
        files.on_episode(run, Row(k, False, -float(k % 9), 5))
    return save_new_table(ensure_dir(tmp_path / "tables"), run, files)


@run_async
async def test_a_long_history_loads_in_the_background_after_the_first_paint(tmp_path, model, monkeypatch):
    import threading

    from uarm_tui.ui.screens import training as training_module

    path = _big_table(tmp_path, model)
    release, real = threading.Event(), training_module.read_history

    def held(*args):  # however fast the machine, the first look comes before the read ends
        release.wait(30)
        return real(*args)

    monkeypatch.setattr(training_module, "read_history", held)
    app = make_app(tmp_path, model, loaded=load_table(path, SCENE))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        first = screen_text(app)
        release.set()
        assert "loading history..." in first and "Learning" in first and screen.history.count == 0, first[-1500:]  # drawn before the CSV is read
        await wait_for(pilot, lambda: screen.history.count == 100_000, timeout=60, what="the history")  # and the charts drawn
        text = screen_text(app)
        assert "loading history" not in text and "ep 100,000" in text


def test_the_qstar_watch_builds_no_scene_model_on_the_event_loop(monkeypatch, model):
    """Opening the dashboard on a big scene must not rebuild its model just to size Q*
    (``scenes/wide-transfer.toml``: seconds of layout checks before the first paint)."""
    from uarm_tui.sim import model as model_module
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.ui.models.session import TrainingSession

    env = PickPlaceEnv(model=model)
    built = []
    original = model_module.SceneModel.__init__
    monkeypatch.setattr(model_module.SceneModel, "__init__", lambda self, *a, **k: (built.append(1), original(self, *a, **k))[1])
    session = TrainingSession(env, RunState(LearnConfig(discount=0.77), 0), measure_qstar=True)
    assert session.qstar is not None and not session.qstar.ready and built == []


@run_async
async def test_the_dashboard_draws_a_first_screen_while_the_scene_model_is_built(tmp_path, monkeypatch):
    import threading

    from uarm_tui.sim import factory as env_module
    from uarm_tui.ui.screens.preparing import PreparingScreen

    release, real = threading.Event(), env_module.scene_model

    def slow_env(*args, **kwargs):  # a scene whose model takes as long as the test wants
        release.wait(30)
        return real(*args, **kwargs)

    monkeypatch.setattr(env_module, "scene_model", slow_env)
    app = UarmApp(DashboardContext(SCENE, LearnConfig(), 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r"))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert isinstance(app.screen, PreparingScreen) and "preparing scene default" in screen_text(app)
        monkeypatch.setattr(env_module, "scene_model", real)
        release.set()
        await wait_for(pilot, lambda: isinstance(app.screen, TrainingScreen), what="the training screen")
        assert "Learning" in screen_text(app)


def test_one_event_style_in_the_dashboard():
    """Workers are @work and report with messages; handlers are @on (issue 21)."""
    import re

    ui = Path(__file__).resolve().parents[1] / "uarm_tui" / "ui"
    found = []
    for path in [ui / "app.py", *sorted((ui / "screens").glob("*.py")), *sorted((ui / "models").glob("*.py"))]:
        text = path.read_text()
        for pattern in (r"threading\.Thread\(", r"call_from_thread", r"run_worker\(", r"\n    def on_(?!mount\b|unmount\b)\w+\(self, (message|event)"):
            found += [f"{path.relative_to(ui)}: {pattern}" for _ in re.finditer(pattern, text)]
    assert found == []
