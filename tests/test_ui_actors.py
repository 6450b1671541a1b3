"""The dashboard with parallel actors ([learn] actors, ``uarm-tui --actors N``): the
live metrics follow the applied episodes and say which actor played them, a save
writes exactly what ``train`` with the same settings writes (actor column
included), the actor processes stop at max_episodes, on reset and on quit,
watching moves is refused, the race stays serial, and the flags are checked
before the terminal is taken over."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from cli_helpers import cli
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode_log import ACTOR_CSV_HEADER, CSV_HEADER
from uarm_tui.learn.run import TrainingRun, run_headless
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.session_history import SessionHistory
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import PickPlaceEnv
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.race import RaceSession
from uarm_tui.ui.screens.training import TrainingScreen
from uarm_tui.ui.widgets.metrics import MetricsPanel

from ui_helpers import run_async, wait_for, press, settle

SCENE = SceneConfig()
SIZE = (120, 40)
EPISODES = 240
ACTORS = LearnConfig(actors=2, publish_every=4, min_episodes=EPISODES, max_episodes=EPISODES)


@pytest.fixture(scope="module")
def model() -> SceneModel:
    return SceneModel(SCENE)


def make_app(tmp_path: Path, model: SceneModel, learn: LearnConfig) -> UarmApp:
    return UarmApp(DashboardContext(SCENE, learn, 0, table_dir=tmp_path / "tables", replay_dir=tmp_path / "replays", model=model))


def training(app: UarmApp) -> TrainingScreen:
    assert isinstance(app.screen, TrainingScreen)
    return app.screen


def alive(pid: int) -> bool:
    """Is process ``pid`` running (not gone, not a zombie waiting to be reaped)?"""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def actor_pids(screen: TrainingScreen) -> list[int]:
    driver = screen.session.run_.actors
    assert driver is not None and driver.pool is not None, "the actors have not started"
    return list(driver.pool.pids())


def wait_until_gone(pids: list[int], seconds: float = 15.0) -> None:
    deadline = time.monotonic() + seconds
    while any(alive(p) for p in pids):
        assert time.monotonic() < deadline, f"actor processes still running: {[p for p in pids if alive(p)]}"
        time.sleep(0.05)


@run_async
async def test_the_dashboard_trains_with_actors_as_train_does_and_shows_them(tmp_path, model):
    reference = run_headless(SCENE, ACTORS, 0, save_to=tmp_path / "train" / "ref.npz")  # what `train --actors 2` writes
    ref_csv = (tmp_path / "train" / "ref.episodes.csv").read_text()
    ref_rows = [line.split(",") for line in ref_csv.splitlines()[1:]]
    per_actor = [sum(row[-1] == str(i) for row in ref_rows) for i in range(2)]
    app = make_app(tmp_path, model, ACTORS)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        assert "2 actors" in str(app.screen.query_one("#title").render())
        await press(pilot, "e")  # one episode: the actors start
        await wait_for(pilot, lambda: screen.history.count == 1, what="one episode")
        pids = actor_pids(screen)
        assert len(pids) == 2 and all(alive(p) for p in pids)
        await press(pilot, "space")
        await wait_for(pilot, lambda: not screen.session.running and screen.history.count == EPISODES, what=f"{EPISODES} episodes")
        text = screen.query_one(MetricsPanel).text
        assert f"actors    2: {per_actor[0]:,} + {per_actor[1]:,} episodes" in text, text
        assert f"last by actor {ref_rows[-1][-1]}" in text, text
        # the actors' moves are not here: the scene shows the next start, not this env's leftovers
        from uarm_tui.ui.models.frames import start_snapshot

        scene = screen.frame.scene
        assert scene.snapshot == start_snapshot(SCENE), scene.snapshot
        assert scene.caption.startswith(f"episode {EPISODES}: ") and f"played by actor {ref_rows[-1][-1]}" in scene.caption
        wait_until_gone(pids)  # max_episodes: nothing more to play, the processes stop
        await press(pilot, "s")
        await wait_for(pilot, lambda: screen.table_name != "new", what="the save")
        saved = tmp_path / "tables" / screen.table_name
        assert saved.with_name(saved.stem + ".episodes.csv").read_text() == ref_csv  # byte for byte, actor column included
        from uarm_tui.learn.storage import load_table, table_checksum

        assert table_checksum(load_table(saved).values) == reference.table_checksum
        await press(pilot, "q")


@run_async
async def test_quitting_and_resetting_stop_the_actor_processes(tmp_path, model):
    learn = LearnConfig(actors=2, min_episodes=100_000, max_episodes=100_000)
    app = make_app(tmp_path, model, learn)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await press(pilot, "space")
        await wait_for(pilot, lambda: screen.history.count > 20, what="some episodes")
        first = actor_pids(screen)
        await press(pilot, "space")  # paused: the actors stay, idle
        await wait_for(pilot, lambda: not screen.session.running, what="the pause")
        assert all(alive(p) for p in first)
        await press(pilot, "r")
        await press(pilot, "d")  # reset anyway: the old run's actors stop
        await wait_for(pilot, lambda: screen.session.progress.episodes == 0, what="the reset")
        wait_until_gone(first)
        await press(pilot, "e")
        await wait_for(pilot, lambda: screen.history.count == 1, what="an episode of the new table")
        second = actor_pids(screen)
        assert set(second).isdisjoint(first) and all(alive(p) for p in second)
        await press(pilot, "q")
        await press(pilot, "d")  # quit without saving
        await settle(pilot)
    wait_until_gone(second)


def notes(app: UarmApp) -> str:
    return " ".join(str(n.message) for n in app._notifications)


@run_async
async def test_watching_moves_and_a_learner_actors_cannot_play_for_are_refused(tmp_path, model):
    from uarm_tui.learn.agents import tabular_learners

    app = make_app(tmp_path, model, ACTORS)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = training(app)
        await press(pilot, "m")
        await press(pilot, "a")
        await settle(pilot)
        assert not screen.session.animated and screen.session._want_actions == 0
        assert "no moves to watch" in notes(app) and "animated mode" in notes(app) and "single actions" in notes(app)
        await press(pilot, "e")
        await wait_for(pilot, lambda: screen.history.count == 1, what="one episode")
        await press(pilot, "n")
        await settle(pilot)
        await press(pilot, *["down"] * tabular_learners().index("dyna-q"), "enter")  # the list starts at qlearning
        await settle(pilot)
        assert "cannot switch to dyna-q" in notes(app) and "count-based bonus" in notes(app), notes(app)
        assert screen.session.learner_name == "qlearning" and screen.session.progress.episodes == 1
        await press(pilot, "q")
        await press(pilot, "d")


def test_the_race_trains_its_lanes_serially(model):
    race = RaceSession(lambda: PickPlaceEnv(model=model), ACTORS, 0, ("qlearning", "sarsa"))
    assert all(lane.run.actors is None for lane in race.lanes)
    assert race.learn.actors == 1 and race.learn.publish_every == ACTORS.publish_every


def test_the_session_csv_has_the_actor_column_and_a_loaded_csv_keeps_its_own(tmp_path):
    saved = run_headless(SCENE, LearnConfig(actors=2, min_episodes=30, max_episodes=30), 0, save_to=tmp_path / "a.npz")
    assert saved.episodes == 30
    written = (tmp_path / "a.episodes.csv").read_text()
    assert written.startswith(ACTOR_CSV_HEADER)
    from uarm_tui.ui.models.past_episodes import read_history

    history, _ = read_history(tmp_path / "a.npz", 30, 500, 100)  # a loaded table's charts read the actor column too
    assert history.count == 30 and history.last.actor == int(written.splitlines()[-1].rsplit(",", 1)[1])
    serial = SessionHistory(tmp_path / "a.npz", 30, actor_column=False)  # a table trained with actors, continued serially
    run = TrainingRun(PickPlaceEnv(SCENE), RunState(LearnConfig(), 0))
    serial.on_episode(run, run.run_one()[0])
    serial.csv.seek(0)
    lines = serial.csv.read().splitlines(keepends=True)
    assert lines[0] == ACTOR_CSV_HEADER and len(lines) == 32
    assert lines[-1].endswith(",\n")  # the learner's own episode: an empty actor cell
    fresh = SessionHistory(actor_column=True)
    fresh.csv.seek(0)
    assert fresh.csv.read() == ACTOR_CSV_HEADER
    plain = SessionHistory()
    plain.csv.seek(0)
    assert plain.csv.read() == CSV_HEADER


def test_bad_actor_flags_are_refused_in_one_line_before_the_dashboard():
    rc, _, err = cli("tui", "--actors", "2", "--ray")
    assert rc == 2 and "--ray: the dashboard runs its actors as local processes" in err and err.count("\n") == 1
    rc, _, err = cli("--actors", "0")
    assert rc == 2 and "--actors: must be in [1, 64], got 0" in err
    rc, _, err = cli("--actors", "2", "--agent", "dyna-q")
    assert rc == 2 and "dyna-q explores by a count-based bonus" in err and err.count("\n") == 1
