"""The planners (dyna-q, prioritized sweeping): what they log, what their
exploration is, and what docs/learners.md says about them and the task."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode_log import csv_row
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.env import PickPlaceEnv

LEARNERS_DOC = Path(__file__).parents[1] / "docs" / "learners.md"
EXPLORATION_SRC = Path(__file__).parents[1] / "uarm_tui" / "learn" / "exploration.py"


def _episodes(agent: str, n: int, **learn: object) -> tuple[list, TrainingRun]:
    t = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(**learn), 0, agent))  # type: ignore[arg-type]
    return [t.train_episode() for _ in range(n)], t


@pytest.mark.parametrize("agent", ["dyna-q", "prioritized-sweeping"])
def test_the_csv_logs_the_epsilon_the_planners_behaviour_really_used(agent) -> None:
    """Under the bonus (their default) the planners ignore epsilon: the CSV says 0, not the schedule's 0.3."""
    results, _ = _episodes(agent, 3)
    assert [r.epsilon for r in results] == [0.0, 0.0, 0.0]
    assert all(csv_row(r).split(",")[5] == "0" for r in results)
    plain, _ = _episodes(agent, 2, exploration_bonus=0.0)  # epsilon-greedy: the schedule, as before
    assert [r.epsilon for r in plain] == [LearnConfig().epsilon_for(1), LearnConfig().epsilon_for(2)]


def test_the_random_baseline_logs_that_every_action_was_random_and_qlearning_its_schedule() -> None:
    randoms, _ = _episodes("random", 2)
    assert [r.epsilon for r in randoms] == [1.0, 1.0]
    q, _ = _episodes("qlearning", 2)
    assert [r.epsilon for r in q] == [0.3, LearnConfig().epsilon_for(2)]  # the seed-0 CSV's column, unchanged


@pytest.mark.parametrize("agent", ["dyna-q", "prioritized-sweeping"])
def test_the_planners_optimism_is_a_flag_whatever_the_weight(agent) -> None:
    """Any weight above 0 is the same learner: untried pairs at q_init + 1 in E."""
    low, t_low = _episodes(agent, 60, exploration_bonus=0.25)
    high, t_high = _episodes(agent, 60, exploration_bonus=8.0)
    assert [csv_row(r) for r in low] == [csv_row(r) for r in high]
    assert t_low.values == t_high.values
    assert t_low.learner.plus == t_high.learner.plus
    off, _ = _episodes(agent, 60, exploration_bonus=0.0)
    assert [csv_row(r) for r in off] != [csv_row(r) for r in low]  # 0 does switch it off


def test_planning_steps_0_makes_dyna_q_and_prioritized_sweeping_the_same_learner() -> None:
    for bonus in (None, 0.0):  # with their optimism and with epsilon-greedy
        dyna, t_dyna = _episodes("dyna-q", 80, planning_steps=0, exploration_bonus=bonus)
        sweep, t_sweep = _episodes("prioritized-sweeping", 80, planning_steps=0, exploration_bonus=bonus)
        assert [csv_row(r) for r in dyna] == [csv_row(r) for r in sweep]
        assert t_dyna.values == t_sweep.values and len(t_dyna.values) > 0
    with_planning, _ = _episodes("dyna-q", 80)
    assert [csv_row(r) for r in with_planning] != [csv_row(r) for r in dyna]  # planning does change the learner
    text = LEARNERS_DOC.read_text()
    assert "--planning-steps 0" in text and "the same\nlearner" in text


def _grasp_predecessors(env: PickPlaceEnv) -> tuple[int, int, list[tuple[int, int]]]:
    """Through the exact model: the pairs that grasp the untouched object, and the
    pairs leading to the state where that grasp happens (``env``: the default scene)."""
    n = int(env.action_space.n)
    seen, todo, into = {env.start_obs}, [env.start_obs], {}
    grasps = []
    while todo:
        s = todo.pop()
        for a in range(n):
            t = env.transition(s, a)
            if t.terminated:
                continue
            nxt = int(t.obs)
            into.setdefault(nxt, []).append((s, a))
            before, after = env.codec.decode(s), env.codec.decode(nxt)
            if not before.holding and after.holding and not before.grasped:
                grasps.append((s, a))
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    assert len(grasps) == 1
    (grasp_state, action) = grasps[0]
    return grasp_state, action, sorted(into[grasp_state])


def test_the_grasp_state_has_the_predecessors_the_docs_say(default_env) -> None:
    # the session's default scene (conftest.py): its whole graph is simulated once for the
    # files that walk it, this one among them
    env = default_env
    grasp_state, action, preds = _grasp_predecessors(env)
    assert env.action_label(action) == "engage"
    assert (env.start_obs, 0) in preds
    assert len(preds) == 8 and {a for _, a in preds} == {0, env.lattice.disengage}
    text = " ".join(LEARNERS_DOC.read_text().split())
    assert "reached only by action 0 from the start" not in text
    assert re.search(rf"That state has {len(preds)} predecessor pairs", text)


def test_the_docs_do_not_call_the_count_bonus_dyna_q_plus() -> None:
    for path in (LEARNERS_DOC, EXPLORATION_SRC):
        text = " ".join(path.read_text().split())
        assert "as in Dyna-Q+" not in text, path
        assert "R-max style" not in text, path
    assert "optimism for untried pairs" in LEARNERS_DOC.read_text()
