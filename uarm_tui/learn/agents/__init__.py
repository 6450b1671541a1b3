"""The learners, by name: ``make_agent(name, values, config)``.

Every learner has the same interface (see :mod:`uarm_tui.learn.agents.base`)
and its docstring states its update rule; docs/learners.md compares them.
"""

from __future__ import annotations

from typing import Any

from uarm_tui.learn.agents.base import TabularAgent, UpdateHook
from uarm_tui.learn.agents.double_q import DoubleQAgent
from uarm_tui.learn.agents.dqn import DQNAgent
from uarm_tui.learn.agents.function_base import TABULAR_HINT, FunctionAgent
from uarm_tui.learn.agents.linear_q import LinearQAgent
from uarm_tui.learn.agents.planning import DynaQAgent, PlanningAgent, PrioritizedSweepingAgent
from uarm_tui.learn.agents.qlearning import QLearningAgent, RandomAgent
from uarm_tui.learn.agents.sarsa import ExpectedSarsaAgent, SarsaAgent
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import AGENTS, LearnConfig
from uarm_tui.learn.episode import Agent
from uarm_tui.learn.values import LearnedValues

AGENT_CLASSES: dict[str, Any] = {  # name -> class: initial_values(env, config, seed), cls(values, config)
    cls.name: cls
    for cls in (
        QLearningAgent, RandomAgent, SarsaAgent, ExpectedSarsaAgent, DoubleQAgent, DynaQAgent, PrioritizedSweepingAgent,
        LinearQAgent, DQNAgent,
    )
}
assert tuple(AGENT_CLASSES) == AGENTS, "config.AGENTS lists the learners in this order"


def make_agent(name: str, values: LearnedValues | None, config: LearnConfig, env: Any = None, seed: int = 0) -> Agent:
    """The learner ``name`` on ``values`` (``None``: the fresh values its class makes
    for ``env``, a network's initialised from ``seed``). A learner that cannot read
    ``env``'s observation is refused in one line."""
    cls = AGENT_CLASSES[name]
    if env is not None and getattr(env.scene, "features", False) and not issubclass(cls, FunctionAgent):
        raise UarmError(
            f'--agent {name} learns a table and cannot read observation = "features" (a float vector); {TABULAR_HINT}'
        )
    if values is None:
        values = cls.initial_values(env, config, seed)
    return cls(values, config)


__all__ = [
    "AGENT_CLASSES", "DQNAgent", "DoubleQAgent", "DynaQAgent", "FunctionAgent", "LinearQAgent", "ExpectedSarsaAgent", "PlanningAgent", "PrioritizedSweepingAgent",
    "QLearningAgent", "RandomAgent", "SarsaAgent", "TabularAgent", "UpdateHook", "make_agent",
]
