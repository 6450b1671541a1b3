"""Actor-learners on one shared table (``--hogwild``, ``[learn] actor_mode = "hogwild"``):
the shared table against the plain one, N = 1 as the serial run byte for byte, N = 2
reaching the stopping rule with a table whose greedy policy is the solver's optimum,
lost actor-learners (also while starting), Ctrl-C and resume, nothing left in
/dev/shm, and the bad settings."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uarm_tui.errors import UarmError
from uarm_tui.learn import shared_table
from uarm_tui.learn.actors.hogwild import HogwildDriver
from uarm_tui.learn.config import LearnConfig, a3c_floor
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.shared_table import SharedQTable
from uarm_tui.learn.solver import solve
from uarm_tui.learn.storage import load_table
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import make_env

from cli_helpers import cli
from test_learn_actors import rows, table_bytes, train
from test_reliability_interrupts import LONG, Proc, assert_consistent

pytestmark = pytest.mark.skipif(not hasattr(os, "memfd_create"), reason="memfd_create (Linux)")


def shm_names() -> set[str]:
    """Shared-memory files (not multiprocessing's named semaphores, which any other
    process on the machine makes and removes meanwhile; the actor-learners use none)."""
    names = os.listdir("/dev/shm") if os.path.isdir("/dev/shm") else []
    return {n for n in names if not n.startswith("sem.")}


# --- the shared table is a QTable -----------------------------------------------------------
OPS = st.lists(st.tuples(st.sampled_from(["row", "set", "towards", "best", "greedy", "values"]), st.integers(0, 19), st.integers(0, 3),
                         st.floats(-50, 50, allow_nan=False)), max_size=60)


@settings(max_examples=60, deadline=None)
@given(OPS, st.sampled_from([0.0, 2.5]))
def test_the_shared_table_answers_every_call_as_the_plain_table_does(ops, q_init):
    plain = QTable(20, 4, q_init)
    shared = SharedQTable.create(QTable(20, 4, q_init))
    try:
        for op, s, a, v in ops:
            if op == "row":
                assert shared.row(s) == plain.row(s)
            elif op == "set":
                shared.row(s)[a] = v
                plain.row(s)[a] = v
            elif op == "towards":  # one cell written in place, against the plain table's row
                assert shared.move_towards(s, a, v, 0.7) == plain.move_towards(s, a, v, 0.7)
            elif op == "best":
                assert shared.best_value(s) == plain.best_value(s)
            elif op == "greedy":
                assert shared.greedy(s) == plain.greedy(s)
            else:
                assert shared.values(s) == plain.values(s) and shared.has_values(s) == plain.has_values(s)
        assert shared.visited() == plain.visited() and len(shared) == len(plain)
        mine, theirs = shared.to_arrays(), plain.to_arrays()
        assert all(mine[k].tobytes() == theirs[k].tobytes() for k in ("states", "values"))
        assert shared.copy() == plain
    finally:
        shared.release()


def test_a_write_in_one_process_is_seen_in_another():
    table = SharedQTable.create(QTable(10, 3, 0.0))
    pid = os.fork()
    if pid == 0:  # the child writes through its own view of the same memory
        table.row(7)[2] = 4.25
        os._exit(0)
    os.waitpid(pid, 0)
    assert table.has_values(7) and table.values(7) == [0.0, 0.0, 4.25]
    table.release()


def test_a_table_over_the_size_bound_is_refused_before_anything_is_allocated(monkeypatch):
    monkeypatch.setattr(shared_table, "MAX_SHARED_BYTES", 1000)
    with pytest.raises(UarmError, match="over the bound"):
        SharedQTable.create(QTable(100, 8, 0.0))


# --- N = 1 is the serial run ------------------------------------------------------------------
# To the stopping rule, from episode 100 on: seeds whose serial runs stop soonest (Q-learning seed 2 at
# episode 1,018 rather than at the default min_episodes' 2,500; SARSA seed 1 at 3,409, seed 2 at 6,078)
@pytest.mark.parametrize("agent, seed", [("qlearning", "2"), ("sarsa", "1")])
def test_one_actor_learner_on_the_shared_table_is_the_serial_run_byte_for_byte(work, agent, seed):
    flags = ("--seed", seed, "--agent", agent, "--min-episodes", "100", "--no-replays", "--out-dir", "out")
    serial = train(*flags, "--name", "serial")
    shared = train(*flags, "--hogwild", "--actors", "1", "--name", "hw")
    assert serial["stop_reason"] == shared["stop_reason"] == "stopping_rule"
    assert Path(serial["csv"]).read_bytes() == Path(shared["csv"]).read_bytes()
    a, b = table_bytes(serial["table"]), table_bytes(shared["table"])
    assert a["states"] == b["states"] and a["values"] == b["values"]
    assert serial["episodes"] == shared["episodes"]


# --- N = 2 ------------------------------------------------------------------------------------
def assert_an_optimal_run_of_two(out: dict) -> None:
    """A run's saved table against the solver's exact optimum, its greedy episode played on a
    fresh environment; and its CSV: every episode once, in order, each with its actor-learner."""
    env = make_env(SceneConfig())
    best = solve(env)
    table = load_table(Path(out["table"])).values
    obs, _ = env.reset()
    total, n = 0.0, 0
    for n in range(1, best.least_actions + 1):
        obs, reward, terminated, truncated, info = env.step(table.greedy_action(obs))
        total += reward
        if terminated or truncated:
            break
    assert info["is_success"] and n == best.least_actions and total == best.best_return
    episodes = rows(out["csv"])
    assert [int(r[0]) for r in episodes] == list(range(1, out["episodes"] + 1))
    assert {int(r[-1]) for r in episodes} == {0, 1}


@pytest.mark.parametrize("epsilon", ["shared", "a3c"])
def test_two_actor_learners_reach_the_stopping_rule_with_an_optimal_greedy_policy(work, epsilon):
    before = shm_names()
    out = train("--seed", "0", "--hogwild", "--actors", "2", "--actor-epsilon", epsilon, "--no-replays",
                "--out-dir", "out", "--name", "two")
    assert out["stop_reason"] == "stopping_rule"
    report = out["actors"]
    assert report["mode"] == "hogwild" and sum(report["applied"]) == out["episodes"]
    assert min(report["applied"]) > 0  # both played
    assert_an_optimal_run_of_two(out)
    assert shm_names() == before


def test_the_a3c_floors_are_drawn_from_the_anchors_set_and_end_each_schedule():
    learn = LearnConfig(actors=4, actor_epsilon="a3c")
    for i in range(4):
        assert a3c_floor(i) in (0.1, 0.01, 0.5)
        assert learn.actor_epsilon_for(10**7, i) == pytest.approx(learn.epsilon * a3c_floor(i))
        assert learn.actor_epsilon_for(1, i) == learn.epsilon
    shares = [a3c_floor(i) for i in range(3000)]  # the anchor's probabilities 0.4, 0.3, 0.3
    assert [round(shares.count(f) / 3000, 1) for f in (0.1, 0.01, 0.5)] == [0.4, 0.3, 0.3]


# --- lost actor-learners ----------------------------------------------------------------------
class KillingDriver(HogwildDriver):
    """Kills child 0 once: while it starts (``starting``) or after its ``at``-th report."""

    def __init__(self, trainer, starting: bool = False, at: int = 0) -> None:
        super().__init__(trainer)
        self.starting, self.at, self.reports, self.kills = starting, at, 0, 0

    def _spawn(self, i: int) -> None:
        super()._spawn(i)
        if self.starting and self.kills == 0:
            self.kills += 1
            os.kill(self._procs[i].pid, signal.SIGKILL)

    def _take(self, i: int, played) -> None:
        super()._take(i, played)
        self.reports += 1
        if self.at and self.reports == self.at and self.kills == 0:
            self.kills += 1
            os.kill(self._procs[i].pid, signal.SIGKILL)


@pytest.mark.parametrize("how", [{"starting": True}, {"at": 40}], ids=["while-starting", "mid-run"])
def test_a_killed_actor_learner_is_started_again_and_every_episode_is_counted(how):
    episodes = 400
    learn = LearnConfig(actors=2, actor_mode="hogwild", max_episodes=episodes, min_episodes=episodes)
    run = TrainingRun(make_env(SceneConfig()), RunState(learn, 3, "qlearning"))
    run.actors = driver = KillingDriver(run, **how)
    seen: list[int] = []
    for r in run.episodes():
        seen.append(r.episode)
    run.close()
    assert driver.kills == 1 and driver.stats.restarts == 1
    assert seen == list(range(1, episodes + 1))
    assert sum(driver.stats.per_actor) == episodes
    assert isinstance(run.values, QTable) and not isinstance(run.values, SharedQTable) and len(run.values) > 0


def test_a_run_dies_in_one_line_when_an_actor_learner_keeps_dying(monkeypatch):
    from uarm_tui.learn.actors import hogwild

    monkeypatch.setattr(hogwild, "MAX_RESTARTS", 2)

    class AlwaysDying(HogwildDriver):
        def _spawn(self, i: int) -> None:
            super()._spawn(i)
            os.kill(self._procs[i].pid, signal.SIGKILL)

    learn = LearnConfig(actors=2, actor_mode="hogwild", max_episodes=50)
    run = TrainingRun(make_env(SceneConfig()), RunState(learn, 3, "qlearning"))
    run.actors = AlwaysDying(run)
    with pytest.raises(UarmError, match="actor-learner 1 was lost 3 times"):
        for _ in run.episodes():
            pass
    run.close()


# --- Ctrl-C and resume --------------------------------------------------------------------------
def test_ctrl_c_saves_consistent_files_exits_130_and_resumes(work):
    before = shm_names()
    out, pause = work / "out", 150
    proc = Proc(work, "train", "--seed", "4", "--hogwild", "--actors", "2", "--no-replays", "--quiet", "--out-dir", "out",
                "--name", "cut", "--episodes", "500", *LONG, UARM_TUI_PAUSE_AT_EPISODE=str(pause))
    proc.wait_marker()
    proc.signal(signal.SIGINT)
    rc, stdout, err = proc.finish()
    assert rc == 130, err
    assert "Traceback" not in err
    assert_consistent(out, "cut", pause)  # every episode counted is in the table, the CSV and the log
    assert load_table(out / "cut.npz").manifest["stop_reason"] == "interrupted"
    rc, _, err = cli("train", "--table", "out/cut.npz", "--force", "--hogwild", "--actors", "2", "--episodes", "100",
                     "--no-replays", "--json", "--out-dir", "out")
    assert rc == 0, err
    assert_consistent(out, "cut", pause + 100)
    assert [int(r[0]) for r in rows(out / "cut.episodes.csv")] == list(range(1, pause + 101))
    assert shm_names() == before


# --- bad settings -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args, words",
    [
        (["--agent", "double-q", "--hogwild", "--actors", "2"], "double-q keeps more than its values"),
        (["--agent", "dyna-q", "--hogwild"], "dyna-q keeps more than its values"),
        (["--hogwild", "--async", "--actors", "2"], "--async and --hogwild are two actor modes"),
    ],
)
def test_bad_hogwild_settings_are_refused_in_one_line(work, args, words):
    rc, out, err = cli("train", "--seed", "0", "--no-replays", "--out-dir", "out", *args)
    assert rc == 2 and words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not any(Path("out").iterdir())


def test_a_rounds_actor_killed_while_starting_is_started_again():
    """The issue's case for the central-learner design: ``actor 0 died while starting
    (exit code None)`` used to end the whole run."""
    from uarm_tui.learn.actors.local import LocalActors

    class DyingOnce(LocalActors):
        killed = 0

        def _start(self, i, values, restore=None):
            super()._start(i, values, restore)
            if i == 0 and DyingOnce.killed == 0:
                DyingOnce.killed += 1
                os.kill(self._procs[i].pid, signal.SIGKILL)

    learn = LearnConfig(actors=2, max_episodes=64, min_episodes=64)
    run = TrainingRun(make_env(SceneConfig()), RunState(learn, 3, "qlearning"))
    run.host_actors(DyingOnce)
    summary = run.execute(64)
    assert DyingOnce.killed == 1 and summary.episodes == 64 and summary.actor_report["restarts"] == 1


def test_actor_learners_read_what_the_others_simulated_from_one_shared_table():
    """What the child simulated is in the shared transition table, and a model reading it
    there gets what a model that shares nothing simulates, without physics."""
    import numpy as np

    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.sim.shared_transitions import ARENA_BYTES

    checked: dict = {}

    class Inspecting(HogwildDriver):
        def close(self) -> None:
            if self._transitions is not None:
                reader, plain = make_env(SceneConfig()), PickPlaceEnv(SceneConfig(), cache=False)
                n = reader.action_space.n
                n_pairs = reader.model.codec.n * n
                index = np.frombuffer(self._transitions.map, dtype="<i8", count=n_pairs)
                childs = np.flatnonzero((index - 1 >= 8 * n_pairs + ARENA_BYTES) & (index > 0))
                reader.share_through(memoryview(self._transitions.map), 0, 2)
                for pair in childs[:400].tolist():
                    code, a = divmod(pair, n)
                    assert reader.transition(code, a) == plain.transition(code, a)
                checked.update(child=len(childs), simulated=reader.simulated_count)
                reader.unshare()
                del index
            super().close()

    learn = LearnConfig(actors=2, actor_mode="hogwild", max_episodes=300, min_episodes=300)
    run = TrainingRun(make_env(SceneConfig()), RunState(learn, 1, "qlearning"))
    run.actors = Inspecting(run)
    for _ in run.episodes():
        pass
    stats = run.actor_stats
    run.close()
    assert checked["child"] > 0 and checked["simulated"] == 0
    assert stats.physics > 0 and stats.duplicated < stats.physics


# --- DQN: actor-learners on one network's weights ---------------------------------------------
TINY_DQN = '[scene]\nobservation = "features"\n[learn.network]\nhidden_units = 8\nlearning_starts = 16\nbatch_size = 8\n'


def test_a_weight_written_by_one_process_is_the_weight_another_reads():
    from uarm_tui.learn.actors.shares import NetworkShare, unbind
    from uarm_tui.learn.agents import make_agent
    from uarm_tui.learn.network_config import NetworkConfig

    scene = SceneConfig(observation="features")
    learn = LearnConfig(network=NetworkConfig(hidden_units=8))
    env = make_env(scene)
    agent = make_agent("dqn", None, learn, env, 0)
    obs, _ = env.reset()
    before = agent.values.action_values(obs)
    share = NetworkShare(agent)
    assert (agent.values.action_values(obs) == before).all()  # sharing moves the weights, it changes none
    pid = os.fork()
    if pid == 0:  # the child's own network on the same memory: one optimiser step of its own
        child = NetworkShare.child_values(share.child_args(), share.segment, env, type("Spec", (), {"agent": "dqn", "learn": learn})())
        for p in child.online.parameters():
            p.data.add_(0.5)
        os._exit(0)
    os.waitpid(pid, 0)
    after = agent.values.action_values(obs)
    assert not np.allclose(after, before)
    unbind(agent.values)
    share.segment.close()
    assert (agent.values.action_values(obs) == after).all()  # the weights outlive the segment


def test_one_dqn_actor_learner_on_shared_weights_is_the_serial_run_byte_for_byte(work):
    Path("tiny.toml").write_text(TINY_DQN)
    common = ("--seed", "1", "--agent", "dqn", "--config", "tiny.toml", "--episodes", "60", "--no-replays", "--out-dir", "out")
    serial = train(*common, "--name", "serial")
    shared = train(*common, "--hogwild", "--actors", "1", "--name", "hw")
    assert Path(serial["csv"]).read_bytes() == Path(shared["csv"]).read_bytes()
    a, b = table_bytes(serial["table"]), table_bytes(shared["table"])
    assert all(a[k] == b[k] for k in ("online", "target", "adam_exp_avg", "adam_exp_avg_sq", "counters"))


def test_two_dqn_actor_learners_train_one_network_and_count_each_state_once(work):
    Path("tiny.toml").write_text(TINY_DQN)
    out = train("--seed", "1", "--agent", "dqn", "--config", "tiny.toml", "--episodes", "80", "--no-replays",
                "--out-dir", "out", "--name", "two", "--hogwild", "--actors", "2")
    report = out["actors"]
    assert report["mode"] == "hogwild" and min(report["applied"]) > 0 and sum(report["applied"]) == 80
    # the states learnt from, counted once over both processes: at most the actions taken, at least one per episode's start
    assert 1 <= out["visited_states"] <= out["steps"]
    assert [int(r[0]) for r in rows(out["csv"])] == list(range(1, 81))


@pytest.mark.parametrize("actors", [1, 2])
def test_a_shared_adam_state_keeps_one_actor_learner_the_serial_run_and_two_train_one_network(actors):
    """The other Hogwild variant (one optimiser state for all, A3C's shared RMSProp): with one
    actor-learner the serial run's weights and moments byte for byte; with two, one run to its budget."""
    from uarm_tui.learn.network_config import NetworkConfig

    scene = SceneConfig(observation="features")
    net = NetworkConfig(hidden_units=8, learning_starts=16, batch_size=8)

    def weights(mode: str, n: int, shared_adam: bool) -> dict:
        learn = LearnConfig(actors=n, actor_mode=mode, max_episodes=60, min_episodes=60, network=net)
        run = TrainingRun(make_env(scene), RunState(learn, 1, "dqn"))
        if shared_adam:
            run.actors.shared_adam = True
        episodes = [r.episode for r in run.episodes()]
        run.close()
        assert episodes == list(range(1, 61))
        return {k: v.tobytes() for k, v in run.values.to_arrays().items()}

    shared = weights("hogwild", actors, True)
    if actors == 1:
        assert shared == weights("rounds", 1, False)
    else:
        assert int(np.frombuffer(shared["counters"], "<i8")[0]) > 0  # Adam stepped: the shared step count moved
