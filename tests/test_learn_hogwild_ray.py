"""Actor-learners on Ray around a parameter server (``--hogwild --ray``): the merge
against an independent reference, one actor-learner over Ray as the serial run, two
reaching the stopping rule with the solver's optimum, a killed Ray actor started
again, Ctrl-C saving consistent files, and Ray missing in one line.

One local Ray (conftest's ``local_ray``, shared with test_sweep_executors.py), which
``train --ray`` uses as it finds it."""

from __future__ import annotations

import os
import signal
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_helpers import cli
from test_learn_actors import rows, table_bytes, train
from test_learn_hogwild import TINY_DQN, assert_an_optimal_run_of_two
from test_reliability_interrupts import LONG, assert_consistent
from uarm_tui.learn.actors.parameter_server import NetworkServer, ParameterServer, Rows, Weights, rows_of
from uarm_tui.learn.actors.ray_hogwild import RayHogwildDriver
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.storage import load_table
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import make_env


@pytest.fixture(scope="module")
def ray(local_ray):
    return local_ray


# --- the merge ------------------------------------------------------------------------------
def push(rows: dict[int, list[float]], base: dict[int, list[float]]) -> Rows:
    return rows_of(rows, 2, base)


VALUES = st.floats(-10, 10, allow_nan=False).map(lambda v: round(v, 3) + 0.1)  # sums that are not exact in binary
ROW = st.lists(VALUES, min_size=2, max_size=2)


@settings(max_examples=80, deadline=None)
@given(st.dictionaries(st.integers(0, 5), ROW, max_size=4), st.lists(st.dictionaries(st.integers(0, 5), ROW, max_size=4), max_size=5))
def test_one_actor_learner_s_pushes_leave_the_server_with_its_copy_exactly(start, batches):
    """However its rows' values were reached, a lone actor-learner's copy and the server's
    table are the same floats after each push, and its pull brings nothing."""
    server = ParameterServer(QTable(6, 2, 0.0), 1)
    server.table.rows = {s: list(r) for s, r in start.items()}
    copy = {s: list(r) for s, r in start.items()}
    for batch in batches:
        base = {s: copy.get(s, [0.0, 0.0]) for s in batch}
        server.merge(0, push(batch, base))
        copy.update({s: list(r) for s, r in batch.items()})
        assert server.table.rows == copy
        assert len(server.pull(0)) == 0


def test_two_actor_learners_differences_are_summed_and_each_pulls_what_it_lacks():
    """Against sums done by hand: each pair gets both differences; a pair only one
    changed is that one's value exactly; each pulls the rows the other changed."""
    server = ParameterServer(QTable(4, 2, 0.0), 2)
    server.table.rows = {0: [1.0, 2.0], 1: [5.0, 5.0]}
    server.merge(0, push({0: [1.5, 2.0], 2: [0.0, -1.0]}, {0: [1.0, 2.0], 2: [0.0, 0.0]}))
    server.merge(1, push({0: [0.5, 2.25], 1: [5.0, 4.0]}, {0: [1.0, 2.0], 1: [5.0, 5.0]}))
    assert server.table.rows == {0: [1.0, 2.25], 1: [5.0, 4.0], 2: [0.0, -1.0]}
    p0, p1 = server.pull(0), server.pull(1)
    assert p0.states.tolist() == [0, 1] and p0.values.tolist() == [[1.0, 2.25], [5.0, 4.0]]
    assert p1.states.tolist() == [0, 2]  # row 0: actor 1's push is not the sum; row 2: actor 0's
    assert len(server.pull(0)) == len(server.pull(1)) == 0


# --- one actor-learner over Ray is the serial run ------------------------------------------------
def test_one_actor_learner_over_ray_with_publish_every_1_is_the_serial_run_byte_for_byte(work, ray):
    """To the stopping rule (at episode 825 for this seed, the earliest of seeds 0-40: a round
    trip an episode): checked after every episode on the server's values, which are then the
    serial run's."""
    flags = ("--seed", "28", "--min-episodes", "100", "--no-replays", "--out-dir", "out")
    serial = train(*flags, "--name", "serial")
    remote = train(*flags, "--hogwild", "--actors", "1", "--publish-every", "1", "--ray", "--name", "ray")
    assert remote["actors"]["where"].startswith("Ray actor-learners") and serial["stop_reason"] == "stopping_rule"
    assert Path(serial["csv"]).read_bytes() == Path(remote["csv"]).read_bytes()
    a, b = table_bytes(serial["table"]), table_bytes(remote["table"])
    assert a["states"] == b["states"] and a["values"] == b["values"]
    assert (remote["episodes"], remote["stop_reason"]) == (serial["episodes"], serial["stop_reason"])


@pytest.mark.parametrize("agent", ["qlearning", "sarsa"])  # sarsa: an update deferred to the next step
def test_one_actor_learner_over_ray_pushing_every_8_ends_with_the_serial_table(work, ray, agent):
    """K > 1: the stopping rule then sees values up to K - 1 episodes ahead, so the
    rule is off here; the episodes and the final table are the serial run's."""
    flags = ("--seed", "5", "--agent", agent, "--episodes", "120", "--min-episodes", "1000", "--no-replays", "--out-dir", "out")
    serial = train(*flags, "--name", "serial")
    remote = train(*flags, "--hogwild", "--actors", "1", "--publish-every", "8", "--ray", "--name", "ray")
    assert remote["actors"]["parameter_server"]["round_trips"] == 15
    a, b = table_bytes(serial["table"]), table_bytes(remote["table"])
    assert a["states"] == b["states"] and a["values"] == b["values"]
    assert Path(serial["csv"]).read_bytes() == Path(remote["csv"]).read_bytes()


# --- two actor-learners ----------------------------------------------------------------------------
def test_two_actor_learners_on_ray_reach_the_stopping_rule_with_an_optimal_greedy_policy(work, ray):
    out = train("--seed", "0", "--hogwild", "--actors", "2", "--ray", "--no-replays", "--out-dir", "out", "--name", "two")
    assert out["stop_reason"] == "stopping_rule"
    report = out["actors"]
    assert report["mode"] == "hogwild" and sum(report["applied"]) == out["episodes"] and min(report["applied"]) > 0
    server = report["parameter_server"]
    assert server["round_trips"] > 0 and server["push_bytes"] > 0 and server["pull_bytes"] > 0
    assert_an_optimal_run_of_two(out)


class KillingDriver(RayHogwildDriver):
    """Kills Ray actor-learner 0 (SIGKILL to its process) after the run's ``at``-th reply."""

    def __init__(self, trainer, at: int) -> None:
        super().__init__(trainer)
        self.at, self.replies, self.killed = at, 0, []

    def _take(self, i, reply) -> None:
        super()._take(i, reply)
        self.replies += 1
        if self.replies == self.at:
            pid = self.pids()[0]
            os.kill(pid, signal.SIGKILL)
            self.killed.append(pid)


def test_a_killed_ray_actor_learner_is_started_again_and_its_episodes_are_played_again(ray):
    episodes = 160
    learn = LearnConfig(actors=2, actor_mode="hogwild", publish_every=4, max_episodes=episodes, min_episodes=episodes)
    run = TrainingRun(make_env(SceneConfig()), RunState(learn, 3, "qlearning"))
    run.actors = driver = KillingDriver(run, at=5)
    seen = [r.episode for r in run.episodes()]
    pids = driver.pids()
    stats = run.actor_stats
    run.close()
    assert len(driver.killed) == 1 and stats.restarts == 1 and driver.killed[0] not in pids
    assert seen == list(range(1, episodes + 1))
    assert sum(stats.per_actor) == episodes and stats.played >= episodes
    assert isinstance(run.values, QTable) and len(run.values) > 0


def test_a_run_dies_in_one_line_when_a_ray_actor_learner_keeps_dying(ray, monkeypatch):
    from uarm_tui.errors import UarmError
    from uarm_tui.learn.actors import ray_hogwild

    monkeypatch.setattr(ray_hogwild, "MAX_RESTARTS", 1)

    class AlwaysKilling(RayHogwildDriver):
        def _take(self, i, reply) -> None:
            super()._take(i, reply)
            if i == 0:
                os.kill(self.pids()[0], signal.SIGKILL)

    learn = LearnConfig(actors=1, actor_mode="hogwild", publish_every=2, max_episodes=50, min_episodes=50)
    run = TrainingRun(make_env(SceneConfig()), RunState(learn, 3, "qlearning"))
    run.actors = AlwaysKilling(run)
    with pytest.raises(UarmError, match="Ray actor-learner 0 was lost 2 times"):
        for _ in run.episodes():
            pass
    run.close()


# --- Ctrl-C ------------------------------------------------------------------------------------------
def test_ctrl_c_saves_consistent_files_exits_130_and_resumes(work, ray, monkeypatch):
    marker, pause = work / "marker", 120
    monkeypatch.setenv("UARM_TUI_PAUSE_AT_EPISODE", str(pause))
    monkeypatch.setenv("UARM_TUI_PAUSE_MARKER", str(marker))

    over = threading.Event()

    def press():  # Ctrl-C once the run pauses after episode ``pause`` (Python hands it to the main thread)
        while not marker.exists() and not over.wait(0.02):
            pass
        if marker.exists() and not over.is_set():
            os.kill(os.getpid(), signal.SIGINT)

    presser = threading.Thread(target=press, daemon=True)
    presser.start()
    try:
        rc, _, err = cli("train", "--seed", "4", "--hogwild", "--actors", "2", "--ray", "--no-replays", "--quiet",
                         "--out-dir", "out", "--name", "cut", "--episodes", "500", *LONG)
    finally:
        over.set()  # a run that ended without pausing gets no stray Ctrl-C later
        presser.join(5)
    assert rc == 130, err
    assert "Traceback" not in err
    out = work / "out"
    assert_consistent(out, "cut", pause)
    assert load_table(out / "cut.npz").manifest["stop_reason"] == "interrupted"
    monkeypatch.delenv("UARM_TUI_PAUSE_AT_EPISODE")
    rc, _, err = cli("train", "--table", "out/cut.npz", "--force", "--hogwild", "--actors", "2", "--ray",
                     "--episodes", "40", "--no-replays", "--json", "--out-dir", "out")
    assert rc == 0, err
    assert_consistent(out, "cut", pause + 40)


# --- refusals -------------------------------------------------------------------------------------
def test_ray_missing_is_one_line_before_any_file(work, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    rc, _, err = cli("train", "--seed", "0", "--hogwild", "--actors", "2", "--ray", "--no-replays", "--out-dir", "out")
    assert rc == 2 and err == (
        "uarm-tui: error: --ray needs Ray, which is not installed here: pip install 'uarm-tui[ray]' "
        "(in a checkout: pip install '.[ray]')\n"
    )
    assert not any(Path("out").iterdir())


def test_too_few_cpus_is_one_line(work, ray):
    n = int(ray.cluster_resources()["CPU"]) + 1  # one more than the Ray in use has
    rc, _, err = cli("train", "--seed", "0", "--hogwild", "--actors", str(n), "--ray", "--no-replays", "--out-dir", "out")
    assert rc == 2 and f"--hogwild --actors {n} on Ray needs {n} CPUs (one per actor-learner)" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not any(Path("out").iterdir())


def test_a_learner_whose_values_cannot_be_shared_is_refused_in_one_line_before_any_file(work):
    rc, _, err = cli("train", "--seed", "0", "--agent", "linear-q", "--hogwild", "--actors", "2", "--ray", "--no-replays",
                     "--out-dir", "out")
    assert rc == 2 and "linear-q" in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not any(Path("out").iterdir())


# --- dqn: the server holds the network's online weights ---------------------------------------------
class FlatValues:
    """What NetworkServer reads and writes of a network's values: its flat weights."""

    def __init__(self, weights) -> None:
        self.weights, self.learnt_from = np.array(weights, dtype="<f4"), 0

    def published(self, changed=None):
        return self.weights.copy()

    def receive(self, payload) -> None:
        self.weights = np.array(payload, dtype="<f4")


def test_one_dqn_actor_learner_s_pushes_leave_the_server_with_its_weights_exactly():
    rng = np.random.default_rng(0)
    start = rng.normal(size=50).astype("<f4")
    server, copy = NetworkServer(FlatValues(start), 1), start.copy()
    for _ in range(20):
        new = (copy + rng.normal(scale=1e-3, size=50).astype("<f4")).astype("<f4")  # sums inexact in float32
        server.merge(0, Weights(new, copy))
        copy = new
        assert server.table.weights.tobytes() == copy.tobytes() and len(server.pull(0)) == 0


def test_two_dqn_actor_learners_differences_are_summed_and_each_pulls_every_weight():
    """Against sums done by hand, in float32."""
    f = np.float32
    server = NetworkServer(FlatValues([1.0, 2.0, 3.0]), 2)
    server.merge(0, Weights(np.array([1.5, 2.0, 3.0], "<f4"), np.array([1.0, 2.0, 3.0], "<f4")))
    server.merge(1, Weights(np.array([0.5, 2.0, 2.0], "<f4"), np.array([1.0, 2.0, 3.0], "<f4")))
    assert server.table.weights.tolist() == [f(1.5) + (f(0.5) - f(1.0)), 2.0, 2.0]
    assert server.pull(0).values.tolist() == server.pull(1).values.tolist() == server.table.weights.tolist()
    assert len(server.pull(0)) == len(server.pull(1)) == 0  # nothing changed since
    server.note_learnt([b"a", b"b"])
    server.note_learnt([b"b", b"c"])
    assert server.table.learnt_from == 3  # each state once, whichever actor-learner reported it


def test_one_dqn_actor_learner_over_ray_is_the_serial_run(work, ray):
    """The CSV and the online weights byte for byte (the optimiser's state is the actor-learner's own)."""
    Path("tiny.toml").write_text(TINY_DQN)
    flags = ("--seed", "1", "--agent", "dqn", "--config", "tiny.toml", "--episodes", "60", "--no-replays", "--out-dir", "out")
    serial = train(*flags, "--name", "serial")
    remote = train(*flags, "--hogwild", "--actors", "1", "--publish-every", "1", "--ray", "--name", "ray")
    assert remote["actors"]["where"].startswith("Ray actor-learners")
    assert Path(serial["csv"]).read_bytes() == Path(remote["csv"]).read_bytes()
    assert table_bytes(serial["table"])["online"] == table_bytes(remote["table"])["online"]


def test_two_dqn_actor_learners_on_ray_train_one_network(work, ray):
    Path("tiny.toml").write_text(TINY_DQN)
    out = train("--seed", "1", "--agent", "dqn", "--config", "tiny.toml", "--episodes", "80", "--no-replays",
                "--out-dir", "out", "--name", "two", "--hogwild", "--actors", "2", "--ray", "--publish-every", "4")
    report = out["actors"]
    assert report["mode"] == "hogwild" and min(report["applied"]) > 0 and sum(report["applied"]) == 80
    assert report["parameter_server"]["pull_bytes"] > 0  # each heard of the other's steps
    assert 1 <= out["visited_states"] <= out["steps"]  # the states learnt from, counted once over both
    assert [int(r[0]) for r in rows(out["csv"])] == list(range(1, 81))
