"""Q* by value iteration agrees with the exact solver, and measures tables correctly."""

from __future__ import annotations

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.qstar import QStar, distance, follow, greedy_optimal
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.solver import solve
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState

DISCOUNT = LearnConfig().discount


@pytest.fixture(scope="module")
def env(default_env):
    return default_env  # the default scene, its graph simulated once per run (conftest.py)


@pytest.fixture(scope="module")
def qstar(env) -> QStar:
    return QStar.compute(env, DISCOUNT)


def test_optimal_return_from_the_start_is_the_solvers(env, qstar) -> None:
    path = qstar.greedy_path(env)
    assert path.success
    assert path.undiscounted_return == solve(env).best_return


def test_greedy_policy_of_qstar_is_the_solvers_optimum(env, qstar) -> None:
    path = qstar.greedy_path(env)
    optimum = solve(env)
    assert len(path.actions) == optimum.least_actions
    assert path.undiscounted_return == optimum.shortest_return == optimum.best_return


def test_qstar_satisfies_the_bellman_optimality_equation(env, qstar) -> None:
    states = sorted(qstar.index)[:: max(1, len(qstar.index) // 40)]
    for obs in states:
        for action in range(0, int(env.action_space.n), 7):
            t = env.transition(obs, action)
            expected = t.reward if t.terminated else t.reward + DISCOUNT * qstar.best(t.obs)
            assert qstar.value(obs, action) == pytest.approx(expected, abs=1e-9)


def test_qstar_is_cached_per_scene_and_discount(env, qstar) -> None:
    from uarm_tui.sim.env import PickPlaceEnv

    assert QStar.compute(PickPlaceEnv(env.scene), DISCOUNT) is qstar
    assert QStar.compute(env, 0.5) is not qstar


def test_a_table_holding_qstar_is_at_distance_zero_and_optimal(env, qstar) -> None:
    table = QTable(env.observation_space.n, env.action_space.n)
    for obs, row in qstar.index.items():
        table.rows[obs] = [float(v) for v in qstar.q[row]]
    assert distance(table, env, DISCOUNT) == 0.0
    assert greedy_optimal(table, env, DISCOUNT)


def test_an_empty_table_is_far_and_not_optimal(env, qstar) -> None:
    table = QTable(env.observation_space.n, env.action_space.n)
    path = follow(env, table.greedy)  # action 0 again and again
    assert distance(table, env, DISCOUNT) == max(abs(qstar.value(s, a)) for s, a in path.pairs) > 0
    assert not greedy_optimal(table, env, DISCOUNT)


def test_greedy_optimal_agrees_with_the_trainer_on_a_trained_table(env) -> None:
    trainer = TrainingRun(env, RunState(LearnConfig(), 0))
    empty = distance(QTable(env.observation_space.n, env.action_space.n), env, DISCOUNT)
    for r in trainer.episodes(budget=1600):
        if r.episode % 200 == 0 or r.episode > 1450:
            assert greedy_optimal(trainer.values, env, DISCOUNT) == trainer.greedy_is_optimal(), r.episode
    assert greedy_optimal(trainer.values, env, DISCOUNT)
    assert distance(trainer.values, env, DISCOUNT) < empty


def test_qstar_from_another_start_agrees_where_both_are_defined(env, qstar) -> None:
    after_first = env.transition(env.start_obs, qstar.greedy(env.start_obs)).obs
    other = QStar.compute(env, DISCOUNT, start=after_first)
    assert other is not qstar and other.start == after_first
    assert other.best(after_first) == pytest.approx(qstar.best(after_first), abs=1e-12)
    assert other.greedy_path(env).actions == qstar.greedy_path(env).actions[1:]


def test_train_qstar_every_writes_the_distance_to_the_truth(capsys, work):
    """``train --qstar-every N``: one row every N episodes, and the last one is what an
    independent computation on the saved table gives."""
    import json

    from cli_helpers import run_cli

    from uarm_tui.learn.qstar import QStar, distance, greedy_optimal
    from uarm_tui.learn.storage import load_table
    from uarm_tui.sim.env import PickPlaceEnv

    rc, out, err = run_cli(capsys, "train", "--episodes", "200", "--qstar-every", "100", "--no-replays", "--json", "--out-dir", "out")
    assert rc == 0, err
    table = json.loads(out)["table"]
    rows = (work / "out" / "seed0.optimum.csv").read_text().splitlines()
    assert rows[0] == "episode,greedy_optimal,q_distance" and [r.split(",")[0] for r in rows[1:]] == ["100", "200"]
    loaded = load_table(table)
    env = PickPlaceEnv()
    qs = QStar.compute(env, loaded.learn.discount)
    episode, optimal, gap = rows[-1].split(",")
    assert float(gap) == pytest.approx(distance(loaded.values, env, loaded.learn.discount, qs))
    assert bool(int(optimal)) == greedy_optimal(loaded.values, env, loaded.learn.discount, qs) is False
