"""The learners, by name: ``make_agent(name, values, config)``.

Every learner has the same interface (see :mod:`uarm_tui.learn.agents.base`)
and its docstring states its update rule; docs/learners.md compares them.
"""

from __future__ import annotations

from typing import Any

from uarm_tui.learn.agents.base import TabularAgent, UpdateHook
from uarm_tui.learn.agents.double_q import DoubleQAgent
from uarm_tui.learn.agents.planning import DynaQAgent, PlanningAgent, PrioritizedSweepingAgent
from uarm_tui.learn.agents.qlearning import QLearningAgent, RandomAgent
from uarm_tui.learn.agents.sarsa import ExpectedSarsaAgent, SarsaAgent
from uarm_tui.learn.config import AGENTS, LearnConfig
from uarm_tui.learn.episode import Agent
from uarm_tui.learn.values import LearnedValues

AGENT_CLASSES: dict[str, Any] = {  # name -> class: initial_values(obs space, action space, config), cls(values, config)
    cls.name: cls
    for cls in (
        QLearningAgent, RandomAgent, SarsaAgent, ExpectedSarsaAgent, DoubleQAgent, DynaQAgent, PrioritizedSweepingAgent,
    )
}
assert tuple(AGENT_CLASSES) == AGENTS, "config.AGENTS lists the learners in this order"


def make_agent(name: str, values: LearnedValues | None, config: LearnConfig, env: Any = None) -> Agent:
    """The learner ``name`` on ``values`` (``None``: the fresh values its class makes
    for ``env``'s spaces)."""
    cls = AGENT_CLASSES[name]
    if values is None:
        values = cls.initial_values(env.observation_space, env.action_space, config)
    return cls(values, config)


__all__ = [
    "AGENT_CLASSES", "DoubleQAgent", "DynaQAgent", "ExpectedSarsaAgent", "PlanningAgent", "PrioritizedSweepingAgent",
    "QLearningAgent", "RandomAgent", "SarsaAgent", "TabularAgent", "UpdateHook", "make_agent",
]
