"""``learn.optimum_log``: the rows of ``NAME.optimum.csv``, from tables whose answer is known."""

from __future__ import annotations

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import EpisodeResult
from uarm_tui.learn.optimum_log import OPTIMUM_HEADER, OptimumLog, optimum_path
from uarm_tui.learn.qstar import QStar
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.run_state import Progress
from learn_fakes import FakeRun

LEARN = LearnConfig()


@pytest.fixture(scope="module")
def env(default_env):
    return default_env  # the default scene: test_learn_qstar computes (and caches) the same Q*


@pytest.fixture(scope="module")
def qstar(env) -> QStar:
    return QStar.compute(env, LEARN.discount)


def qstar_table(env, qstar: QStar) -> QTable:
    table = QTable(env.observation_space.n, env.action_space.n)
    for obs, row in qstar.index.items():
        table.rows[obs] = [float(v) for v in qstar.q[row]]
    return table


def result(k: int) -> EpisodeResult:
    return EpisodeResult(k, True, 3.0, 6, 0, 0.1, 7, False)


def test_a_row_every_n_episodes_and_the_file_only_on_commit(tmp_path, env, qstar):
    target = optimum_path(tmp_path / "run.npz")
    assert target.name == "run.optimum.csv"
    log = OptimumLog(target, every=2)
    run = FakeRun(env, qstar_table(env, qstar), LEARN, Progress())
    for k in range(1, 6):
        log.on_episode(run, result(k))
    assert not target.exists()
    log.file.commit()
    assert target.read_text() == OPTIMUM_HEADER + "2,1,0\n4,1,0\n"  # Q* itself: optimal, at distance 0


def test_a_table_off_the_optimum_by_a_known_amount(tmp_path, env, qstar):
    """Q* everywhere but one action on the optimal path, lowered below the
    others: greedy is no longer optimal. Q* raised by 0.5 everywhere keeps greedy
    optimal at distance exactly 0.5."""
    shifted = qstar_table(env, qstar)
    for obs in shifted.rows:
        shifted.rows[obs] = [v + 0.5 for v in shifted.rows[obs]]
    run = FakeRun(env, shifted, LEARN, Progress())
    log = OptimumLog(tmp_path / "a.optimum.csv", every=1)
    assert log.row(run, 7) == "7,1,0.5\n"

    broken = qstar_table(env, qstar)
    start, first = env.start_obs, qstar.greedy_path(env).actions[0]
    row = list(broken.rows[start])
    row[first] = min(row) - 1.0
    broken.rows[start] = row
    episode, optimal, gap = log.row(FakeRun(env, broken, LEARN, Progress()), 8).strip().split(",")
    assert (episode, optimal) == ("8", "0")
    assert float(gap) >= 0.0
    log.file.abort()
