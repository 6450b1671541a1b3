"""The dashboard's training session and its helpers, without Textual: the worker
thread's protocol (batches, gating, saves at safe points), bounded histories,
non-colliding table names, and the heatmap's numbers laid out on the lattice."""

from __future__ import annotations

import threading
from pathlib import Path
import time

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.storage import load_table
from uarm_tui.learn.run_state import Progress
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.models.heatmap_model import POSITIONS, action_view, greedy_index, position_view
from uarm_tui.ui.models.history import CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE, EpisodeHistory, EpisodeSummary
from uarm_tui.ui.models.session import TrainingSession
from uarm_tui.learn.session_history import SessionHistory
from uarm_tui.ui.models.table_files import save_new_table, table_files, table_stem
from uarm_tui.learn.run_state import RunState

SCENE = SceneConfig()


@pytest.fixture(scope="module")
def model() -> SceneModel:
    """One transition cache for the module: same results, much faster episodes."""
    return SceneModel(SCENE)


class Recorder:
    """A Publisher that keeps everything, with events to wait on."""

    def __init__(self) -> None:
        self.batches: list[tuple[EpisodeSummary, ...]] = []
        self.frames = []
        self.notices: list[tuple[str, str]] = []
        self.changed = threading.Condition()

    def _note(self) -> None:
        with self.changed:
            self.changed.notify_all()

    def episodes(self, batch):
        self.batches.append(batch)
        self._note()

    def frame(self, frame):
        self.frames.append(frame)
        self._note()

    def _notice(self, kind, text):
        self.notices.append((kind, text))
        self._note()

    def saved(self, path):
        self._notice("saved", str(path))

    def failed(self, text):
        self._notice("error", text)

    def stopped(self, text):
        self._notice("stopped", text)

    def replaced(self, text):
        self._notice("replaced", text)

    def wait(self, condition, timeout: float = 20.0) -> None:
        deadline = time.monotonic() + timeout
        with self.changed:
            while not condition():
                left = deadline - time.monotonic()
                assert left > 0, "timed out"
                self.changed.wait(left)

    @property
    def summaries(self) -> list[EpisodeSummary]:
        return [s for b in self.batches for s in b]


@pytest.fixture
def running(model):
    """A session whose worker runs in a thread; closed afterwards."""
    sessions = []

    def start(config: LearnConfig = LearnConfig(), **kw) -> tuple[TrainingSession, Recorder]:
        s = TrainingSession(PickPlaceEnv(model=model), RunState(config, 0), **kw)
        rec = Recorder()
        t = threading.Thread(target=s.run, args=(rec,), daemon=True)
        t.start()
        sessions.append((s, t))
        return s, rec

    yield start
    for s, t in sessions:
        s.close()
        t.join(10)
        assert not t.is_alive()


def test_full_speed_training_publishes_every_episode_once_and_matches_headless(running, model):
    config = LearnConfig(min_episodes=300, max_episodes=300)
    s, rec = running(config)
    s.start()
    rec.wait(lambda: any(k == "stopped" for k, _ in rec.notices))
    episodes = [e.episode for e in rec.summaries]
    assert episodes == list(range(1, 301))  # none dropped, none twice, in order
    # the dashboard trains exactly as the headless trainer does (same seed, same table)
    headless = TrainingRun(PickPlaceEnv(model=model), RunState(config, 0))
    results = list(headless.episodes())
    assert [(r.reward, r.actions, r.explorations) for r in results] == [(e.reward, e.actions, e.explorations) for e in rec.summaries]
    assert s.run_.values == headless.values
    assert not s.running and s.unsaved


def test_step_action_runs_exactly_one_action_then_waits(running):
    s, rec = running()
    for n in range(1, 6):
        s.step_action()
        rec.wait(lambda: len([f for f in rec.frames if f.in_episode]) == n)
        time.sleep(0.05)  # it must stay put, not run on
        assert s.generation == n  # one learning update per request
        last = [f for f in rec.frames if f.in_episode][-1]
        assert "step " in last.scene.caption and last.chosen is not None
    assert sum(e.actions for e in rec.summaries) == s.progress.steps  # episodes that ended meanwhile
    before = s.progress.episodes
    s.step_episode()  # finishes the episode in progress (or plays one)
    rec.wait(lambda: s.progress.episodes == before + 1)
    time.sleep(0.05)
    assert not s.running and len(rec.summaries) == before + 1


def test_save_mid_episode_writes_the_table_of_the_episode_boundary(running, tmp_path):
    s, rec = running()
    s.step_episode()
    rec.wait(lambda: len(rec.summaries) == 1)
    time.sleep(0.05)
    boundary = s.run_.values.copy()
    s.step_action()
    rec.wait(lambda: any(f.in_episode for f in rec.frames))
    assert s.run_.values != boundary  # the first action already learnt something

    s.save(tmp_path)
    rec.wait(lambda: any(k == "saved" for k, _ in rec.notices))
    saved = next(p for k, p in rec.notices if k == "saved")
    loaded = load_table(saved, SCENE)
    assert loaded.values == boundary and loaded.progress["episodes"] == 1
    rows = Path(saved).with_name(Path(saved).stem + ".episodes.csv").read_text().splitlines()
    assert len(rows) == 2 and rows[1].startswith("1,")  # the boundary's CSV: header and episode 1
    assert s.unsaved  # the half episode is still unsaved


def test_reset_aborts_the_episode_and_starts_from_an_empty_table(running):
    s, rec = running()
    s.step_episode()
    s.step_action()
    rec.wait(lambda: any(f.in_episode for f in rec.frames))
    s.replace("reset")
    rec.wait(lambda: ("replaced", "reset") in rec.notices)
    assert len(s.run_.values) == 0 and s.progress == Progress() and not s.unsaved


def test_history_keeps_totals_but_a_bounded_window():
    h = EpisodeHistory(window=50, rolling=10)
    for k in range(1, 1001):
        h.add(EpisodeSummary(k, k % 3 == 0, k % 2, -1.0 * k, 5, 0.1, 7 if k % 3 == 0 else 2, False))
    assert h.count == 1000 and h.successes == 333 and h.steps == 5000
    assert len(h.rewards) == len(h.outcomes) == len(h.success_rate) == 50
    assert list(h.episodes) == list(range(951, 1001))
    assert h.success_rate[-1] == pytest.approx(sum(1 for k in range(991, 1001) if k % 3 == 0) / 10)
    assert (h.outcomes[-5], h.outcomes[-2], h.outcomes[-1]) == (CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE)  # 996, 999, 1000
    assert EpisodeSummary(1, True, 0, 12, 5, 0, 7, False).outcome == CLEAN_SUCCESS
    assert EpisodeSummary(1, True, 2, 8, 9, 0, 7, False).outcome == EXPLORED_SUCCESS
    assert EpisodeSummary(1, False, 0, -20, 100, 0, 8, True).outcome == FAILURE



def test_history_batches_match_the_series_recomputed_from_every_episode():
    """A large batch (full speed) skips episodes the window would push out at once:
    the series and totals must be those recomputed here from the whole list."""
    rng = __import__("random").Random(3)
    window, rolling = 50, 10
    all_eps = [EpisodeSummary(k, rng.random() < 0.4, rng.randrange(3), rng.uniform(-30, 10), rng.randrange(1, 20), 0.1, 7, False) for k in range(1, 2001)]
    h = EpisodeHistory(window=window, rolling=rolling)
    at = 0
    for size in [1, 3, 49, 50, 51, 59, 60, 61, 200, 7, 1000, 2, 0, 9]:
        h.extend(tuple(all_eps[at:at + size]))
        at += size
        seen = all_eps[:at]
        assert (h.count, h.steps) == (at, sum(e.actions for e in seen))
        assert h.successes == sum(e.success for e in seen)
        assert h.clean_successes == sum(1 for e in seen if e.success and not e.explorations)
        last = seen[-window:]
        assert list(h.episodes) == [e.episode for e in last] and list(h.rewards) == [e.reward for e in last]
        assert list(h.actions) == [e.actions for e in last] and list(h.outcomes) == [e.outcome for e in last]
        rates = [sum(e.success for e in seen[max(0, i - rolling + 1):i + 1]) / len(seen[max(0, i - rolling + 1):i + 1]) for i in range(len(seen))]
        assert list(h.success_rate) == rates[-window:]
        assert h.last == (seen[-1] if seen else None)

def _run_and_files(episodes: int = 7):
    run = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 0))
    files = SessionHistory()
    run.observe(files)
    for _ in range(episodes):
        run.run_one()
    return run, files


def test_dashboard_saves_never_overwrite_a_table(tmp_path):
    run, files = _run_and_files()
    stem = table_stem(0, "qlearning", 7)
    (tmp_path / f"{stem}.npz").write_bytes(b"someone else's table")
    first = save_new_table(tmp_path, run, files)
    second = save_new_table(tmp_path, run, files)
    assert (first.name, second.name) == (f"{stem}-2.npz", f"{stem}-3.npz")
    assert (tmp_path / f"{stem}.npz").read_bytes() == b"someone else's table"
    assert load_table(second, SCENE).values == run.values
    assert [p.name for p in sorted(table_files(tmp_path))] == [f"{stem}-2.npz", f"{stem}-3.npz", f"{stem}.npz"]
    assert (tmp_path / f"{stem}-2.episodes.csv").is_file() and (tmp_path / f"{stem}-2.log").is_file()
    assert load_table(second, SCENE).manifest["history"][0]["episodes"] == [1, 7]  # the run's own manifest
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]  # no staging leftovers


def test_save_into_a_read_only_place_is_a_one_line_error(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    run, files = _run_and_files(1)
    with pytest.raises(UarmError, match="not a directory"):
        save_new_table(target, run, files)


def test_action_view_lays_each_move_on_its_target_and_marks_the_greedy_one():
    env = PickPlaceEnv()
    lat = env.lattice
    values = [0.0] * lat.n_actions
    best = lat.move_action(3, 2, 4)
    values[best] = 7.25
    values[lat.engage] = -3.0
    data = action_view(lat, values, "t")
    assert data.best == best == greedy_index(values)
    tx, ty, tz = lat.target_shape
    assert len(data.panels) == tz and all(len(p.rows) == ty and len(p.rows[0]) == tx for p in data.panels)
    panel = data.panels[4 - 1]  # height level iz=4
    assert panel.title == f"z={lat.coord(4, 2):.2f}"
    cell = panel.rows[ty - 2][3 - 1]  # rows top-down: iy=2 is second from the bottom
    assert cell.key == best and cell.value == 7.25
    assert data.cell(lat.engage).value == -3.0 and data.extras[0].label == "engage"
    assert data.value_range() == (-3.0, 7.25)


def test_position_view_shows_max_q_where_states_were_visited():
    env = PickPlaceEnv()
    lat, codec = env.lattice, env.codec
    start = codec.decode(env.start_obs)
    table = QTable(codec.n, lat.n_actions)
    here = lat.cell(2, 1, 3)
    row = table.row(codec.encode(start._replace(gripper=here)))
    row[5], row[9] = 4.0, 9.5
    table.row(env.start_obs)[0] = -2.0
    data = position_view(lat, codec, table, start, "t")
    assert data.view == POSITIONS and data.best == here and data.current == start.gripper
    assert data.cell(here).value == 9.5
    assert data.cell(start.gripper).value == 0.0  # max of (-2, 0, 0, ...)
    assert data.cell(lat.cell(0, 0, 0)).value is None  # never visited


def test_frames_carry_a_frozen_picture_of_the_table_not_the_table(running):
    """The worker publishes the heatmap's numbers already laid out; training on
    afterwards must not change a frame that was already handed over."""
    import dataclasses as dc

    s, rec = running(LearnConfig(min_episodes=10**6, max_episodes=10**6))
    s.step_episode()
    rec.wait(lambda: len(rec.summaries) == 1 and any(not f.in_episode for f in rec.frames[1:]))
    frame = [f for f in rec.frames if not f.in_episode][-1]
    assert not any(isinstance(getattr(frame, f.name), QTable) for f in dc.fields(frame))
    values = {c.key: c.value for c in frame.heat.actions.cells()}
    positions = [c.value for c in frame.heat.positions.cells()]
    assert values == dict(enumerate(s.run_.values.values(frame.q_obs)))  # what the table held
    for _ in range(50):
        s.step_episode()
    rec.wait(lambda: len(rec.summaries) == 51)
    assert dict(enumerate(s.run_.values.values(frame.q_obs))) != values  # the table learnt on...
    assert {c.key: c.value for c in frame.heat.actions.cells()} == values  # ...the frame did not change
    assert [c.value for c in frame.heat.positions.cells()] == positions
    with pytest.raises(dc.FrozenInstanceError):
        frame.heat.actions.panels = ()


@pytest.mark.parametrize("animated", [False, True])
def test_a_batch_of_episodes_goes_out_with_its_frame_never_before_the_frame_is_built(running, model, monkeypatch, animated):
    """With dqn a frame's heatmap and map take long: a batch published before them
    showed ``last 13`` beside ``episode 11`` until its frame came."""
    from uarm_tui.ui.models import session as session_module

    log: list[str] = []
    real = session_module.heat_views
    monkeypatch.setattr(session_module, "heat_views", lambda *a, **k: (log.append("built"), real(*a, **k))[1])
    s, rec = running(LearnConfig(min_episodes=6, max_episodes=6))
    rec.episodes = lambda batch: (log.append("episodes"), Recorder.episodes(rec, batch))
    rec.frame = lambda frame: (log.append("frame"), Recorder.frame(rec, frame))
    s.set_animated(animated)
    s.set_pace(0.01)
    s.start()
    rec.wait(lambda: len(rec.summaries) == 6 and log[-1] == "frame")
    assert all(log[i + 1] == "frame" for i, what in enumerate(log) if what == "episodes"), log
    assert rec.frames[-1].progress.episodes == rec.summaries[-1].episode
