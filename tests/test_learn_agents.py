"""Each learner's update rule, checked against one update computed by hand.

Tables here have 4 actions so the expected numbers are easy to follow:
learn_rate 0.5 and discount 0.8 unless a test says otherwise.
"""

from __future__ import annotations

import math
import random

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import LEARNERS, QLearningAgent, RandomAgent, make_agent, tabular_learners
from uarm_tui.learn.config import LearnConfig, learn_from_mapping
from uarm_tui.learn.exploration import CountBonus
from uarm_tui.learn.model import LearnedModel
from uarm_tui.learn.qtable import QTable

PLAIN = LearnConfig(learn_rate=0.5, discount=0.8)


class FixedRng:
    """A stand-in generator: ``random()`` and ``randrange()`` return what it is told."""

    def __init__(self, uniform: float = 0.9, index: int = 0) -> None:
        self.uniform = uniform
        self.index = index

    def random(self) -> float:
        return self.uniform

    def randrange(self, n: int) -> int:
        return min(self.index, n - 1)


def agent_with(name: str, rows: dict[int, list[float]], config: LearnConfig = PLAIN):
    table = QTable(100, 4, config.q_init)
    for s, r in rows.items():
        table.rows[s] = list(r)
    return make_agent(name, table, config)


def test_every_configured_agent_can_be_made_and_states_its_rule() -> None:
    for name in tabular_learners():  # the function learners: test_learn_function_agents.py
        agent = make_agent(name, QTable(10, 4), LearnConfig())
        assert agent.name == name
        doc = type(agent).__doc__ or ""
        assert "Q[" in doc or name == "random" or "A[" in doc, name
        assert agent.update_hook is None
        agent.begin_episode()  # every learner has it
    assert make_agent("qlearning", QTable(1, 2), LearnConfig()).__class__ is QLearningAgent
    assert make_agent("random", QTable(1, 2), LearnConfig()).__class__ is RandomAgent


def test_qlearning_update_by_hand() -> None:
    a = agent_with("qlearning", {7: [2.0, 0.0, -1.0, 0.0]})
    a.learn(3, 1, -1.0, 7, False)  # 0 + 0.5 * (-1 + 0.8 * 2 - 0) = 0.3
    assert a.table.row(3)[1] == pytest.approx(0.3)
    a.learn(3, 2, 10.0, 7, True)  # terminal: 0 + 0.5 * (10 - 0) = 5
    assert a.table.row(3)[2] == pytest.approx(5.0)


def test_sarsa_waits_for_the_next_action_then_uses_its_value() -> None:
    a = agent_with("sarsa", {7: [2.0, 4.0, 0.0, 0.0]})
    a.learn(3, 0, -1.0, 7, False)
    assert a.table.row(3)[0] == 0.0  # deferred: the next action is not known yet
    action, explored = a.act(7, 0.0, FixedRng())
    assert (action, explored) == (1, False)
    assert a.table.row(3)[0] == pytest.approx(0.5 * (-1.0 + 0.8 * 4.0))  # 1.1


def test_sarsa_uses_the_exploratory_action_it_took() -> None:
    a = agent_with("sarsa", {7: [2.0, 4.0, 0.0, 0.0]})
    a.learn(3, 0, -1.0, 7, False)
    action, explored = a.act(7, 1.0, FixedRng(uniform=0.0, index=2))  # epsilon 1: random action 2
    assert (action, explored) == (2, True)
    assert a.table.row(3)[0] == pytest.approx(0.5 * (-1.0 + 0.8 * 0.0))  # -0.5, not Q-learning's 1.1


def test_sarsa_truncated_step_bootstraps_from_the_expected_value() -> None:
    a = agent_with("sarsa", {7: [2.0, 0.0, 0.0, 2.0]})
    a.act(5, 0.5, FixedRng())  # the episode's epsilon: 0.5
    a.learn(3, 0, -1.0, 7, False)  # then the episode is truncated: no act() follows
    a.begin_episode()
    # expected value of s' = 0.5 * mean(2, 0, 0, 2) + 0.5 * max = 0.5 + 1 = 1.5
    assert a.table.row(3)[0] == pytest.approx(0.5 * (-1.0 + 0.8 * 1.5))  # 0.1
    a.begin_episode()
    assert a.table.row(3)[0] == pytest.approx(0.1)  # applied once


def test_sarsa_terminal_step_is_applied_at_once() -> None:
    a = agent_with("sarsa", {})
    a.learn(3, 2, 10.0, 9, True)
    assert a.table.row(3)[2] == pytest.approx(5.0)


def test_expected_sarsa_update_by_hand() -> None:
    a = agent_with("expected-sarsa", {7: [4.0, 0.0, 0.0, 0.0]})
    a.act(5, 0.2, FixedRng())
    a.learn(3, 1, -1.0, 7, False)
    # 0.2 * mean(4, 0, 0, 0) + 0.8 * 4 = 0.2 + 3.2 = 3.4; 0.5 * (-1 + 0.8 * 3.4) = 0.86
    assert a.table.row(3)[1] == pytest.approx(0.86)


def test_double_q_updates_one_estimate_valued_by_the_other() -> None:
    a = agent_with("double-q", {})
    a.a.rows[7] = [1.0, 3.0, 0.0, 0.0]  # A's best in s' is action 1 ...
    a.b.rows[7] = [5.0, 2.0, 0.0, 0.0]  # ... which B values at 2 (not B's own best, 5)
    a.act(5, 0.0, FixedRng(uniform=0.1))  # the coin (0.1 < 0.5) picks A
    a.learn(3, 0, 0.0, 7, False)
    assert a.a.row(3)[0] == pytest.approx(0.5 * (0.0 + 0.8 * 2.0))  # 0.8
    assert a.b.row(3)[0] == 0.0
    assert a.table.row(3)[0] == pytest.approx(0.4)  # the saved table: the average


def test_dyna_q_plans_with_what_it_remembers() -> None:
    config = LearnConfig(planning_steps=1, exploration_bonus=0.0)
    a = agent_with("dyna-q", {}, config)
    a.act(0, 0.0, FixedRng(index=0))  # planning draws pairs[0]
    a.learn(0, 0, -1.0, 1, False)  # full backup: -1 + 0.8 * 0 = -1
    assert a.table.row(0)[0] == pytest.approx(-1.0)
    a.learn(1, 2, 5.0, 9, True)  # Q[1][2] = 5; planning then replays (0, 0): -1 + 0.8 * 5 = 3
    assert a.table.row(1)[2] == pytest.approx(5.0)
    assert a.table.row(0)[0] == pytest.approx(3.0)


@pytest.mark.parametrize("steps, expected", [(0, -1.0), (1, 3.0)])
def test_prioritized_sweeping_walks_back_to_predecessors(steps: int, expected: float) -> None:
    config = LearnConfig(planning_steps=steps, exploration_bonus=0.0)
    a = agent_with("prioritized-sweeping", {}, config)
    a.learn(0, 0, -1.0, 1, False)
    a.learn(1, 2, 5.0, 9, True)  # the value of state 1 changed: (0, 0), which leads to it, is queued
    assert a.table.row(0)[0] == pytest.approx(expected)


def test_planners_never_touch_an_environment() -> None:
    import inspect

    import uarm_tui.learn.agents.planning as planning
    import uarm_tui.learn.model as model

    for module in (planning, model):
        assert "transition(" not in inspect.getsource(module).replace("``transition``", "")


def test_update_hook_sees_every_update() -> None:
    seen = []
    a = agent_with("qlearning", {7: [2.0, 0.0, 0.0, 0.0]})
    a.update_hook = lambda *args: seen.append(args)
    a.learn(3, 1, -1.0, 7, False)
    assert seen == [(3, 1, 0.0, pytest.approx(0.3), -1.0, 7, False)]
    p = agent_with("prioritized-sweeping", {}, LearnConfig(planning_steps=1, exploration_bonus=0.0))
    calls = []
    p.update_hook = lambda *args: calls.append(args[:4])
    p.learn(0, 0, -1.0, 1, False)
    p.learn(1, 2, 5.0, 9, True)
    assert calls == [(0, 0, 0.0, -1.0), (1, 2, 0.0, 5.0), (0, 0, -1.0, pytest.approx(3.0))]


def test_count_bonus_scores_and_safe_first_ties() -> None:
    c = CountBonus(4, 2.0)
    assert c.bonus(0) == 2.0 and c.bonus(3) == pytest.approx(1.0)
    c.record(5, 0, -10.0, True)  # action 0 ended an episode the first time it was tried
    c.record(6, 1, -1.0, False)  # action 1 did not
    assert c.failure_share(0) == pytest.approx(2 / 3) and c.failure_share(1) == pytest.approx(1 / 3)
    scores = c.scores(8, [0.0, 0.0, 0.0, 0.0])  # state 8: nothing tried, all tie at the bonus
    assert scores == [2.0] * 4
    # untried ties: action 1 (share 1/3) beats 2 and 3 (prior 1/2) and 0 (2/3)
    assert c.choose(8, scores, FixedRng(index=3)) == 1
    c.record(8, 1, -1.0, False)
    assert c.scores(8, [0.0] * 4)[1] == pytest.approx(2.0 / math.sqrt(2.0))


def test_bonus_replaces_epsilon_and_counts_as_exploration() -> None:
    a = agent_with("qlearning", {3: [1.0, 0.0, 0.0, 0.0]}, LearnConfig(exploration_bonus=5.0))
    a.explorer.record(3, 0, -1.0, False)  # tried once: 1 + 5 / sqrt 2 = 4.54 < 0 + 5
    action, explored = a.act(3, 1.0, FixedRng(uniform=0.0, index=0))  # epsilon 1 is ignored
    assert action in (1, 2, 3) and explored


def test_planner_exploration_values_start_optimistic() -> None:
    a = agent_with("dyna-q", {}, LearnConfig(exploration_bonus=2.0, q_init=0.5, planning_steps=0))
    assert a.plus.row(4) == [1.5] * 4  # q_init + UNTRIED_OPTIMISM, whatever the weight
    a.learn(4, 1, -1.0, 4, False)  # E[4][1] = -1 + 0.8 * max E[4] = -1 + 0.8 * 1.5 = 0.2
    assert a.plus.row(4)[1] == pytest.approx(0.2)
    assert a.table.row(4)[1] == pytest.approx(-1.0 + 0.8 * 0.5)  # the plain table: no bonus


def test_new_learners_count_a_tie_other_than_the_test_policys_as_exploration() -> None:
    rows = {3: [0.0, 0.0, 0.0, 0.0]}
    assert agent_with("qlearning", rows).act(3, 0.0, FixedRng(index=2)) == (2, False)  # the report's meaning
    assert agent_with("sarsa", rows).act(3, 0.0, FixedRng(index=2)) == (2, True)
    assert agent_with("sarsa", rows).act(3, 0.0, FixedRng(index=0)) == (0, False)


def test_learned_model_keeps_the_last_outcome_and_predecessors() -> None:
    m = LearnedModel()
    m.record(0, 1, -1.0, 5, False)
    m.record(2, 3, -1.0, 5, False)
    assert m.leading_to(5) == [(0, 1), (2, 3)]
    m.record(0, 1, -10.0, 6, True)
    assert m.outcome(0, 1) == (-10.0, 6, True) and m.leading_to(5) == [(2, 3)] and len(m) == 2


@pytest.mark.parametrize(
    "key, value",
    [("planning_steps", -1), ("planning_steps", 1.5), ("exploration_bonus", -0.1), ("exploration_bonus", float("nan")),
     ("priority_threshold", -1.0), ("exploration_bonus", "count")],
)
def test_new_settings_are_validated(key: str, value: object) -> None:
    with pytest.raises(UarmError, match=f"learn.{key}"):
        learn_from_mapping({key: value}, "x.toml")


def test_bonus_defaults_per_learner() -> None:
    c = LearnConfig()
    bonus = {name: c.bonus_for(entry.cls.default_bonus) for name, entry in LEARNERS.items()}
    assert {n for n, b in bonus.items() if b > 0} == {"dyna-q", "prioritized-sweeping"}  # the planners alone
    assert LearnConfig(exploration_bonus=0.0).bonus_for(LEARNERS["dyna-q"].cls.default_bonus) == 0.0
    assert LearnConfig(exploration_bonus=3.0).bonus_for(LEARNERS["qlearning"].cls.default_bonus) == 3.0


def test_every_new_setting_has_a_train_flag() -> None:
    from uarm_tui.commands.common import LEARN_FLAGS

    for key in ("planning_steps", "exploration_bonus", "priority_threshold"):
        assert key in LEARN_FLAGS


def test_random_agent_ignores_the_bonus() -> None:
    a = agent_with("random", {}, LearnConfig(exploration_bonus=4.0))
    assert a.explorer is None
    assert a.act(3, 0.0, random.Random(1))[1] is True
