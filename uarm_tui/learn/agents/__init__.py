"""The learners, by name: ``make_agent(name, values, config)``.

Every learner has the same interface (see :mod:`uarm_tui.learn.agents.base`)
and its docstring states its update rule; docs/learners.md compares them.
"""

from __future__ import annotations

import dataclasses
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
from uarm_tui.learn.config import AGENTS, FUNCTION_AGENTS, HOGWILD_AGENTS, LearnConfig
from uarm_tui.learn.function_values import DQN_STORAGE, LINEAR_STORAGE
from uarm_tui.learn.learner import Learner
from uarm_tui.learn.qtable import STORAGE as TABLE
from uarm_tui.learn.values import LearnedValues, ValuesKind

@dataclasses.dataclass(frozen=True)
class LearnerEntry:
    """One learner, by name: its class and what the rest of the project may ask of it
    without looking at the name (docs/architecture.md, "The learner seam")."""

    cls: Any  # initial_values(env, config, seed), cls(values, config)
    storage: ValuesKind = TABLE  # how its table files are checked and loaded (its values' ``kind``)
    needs_torch: bool = False  # its values are a torch network: a worker imports torch first
    hogwild: str | None = None  # how actor-learners share its values ("table", "network"), None: they cannot
    features: bool = False  # reads the feature observation (a float vector), not a table's integer views


LEARNERS: dict[str, LearnerEntry] = {e.cls.name: e for e in (
    LearnerEntry(QLearningAgent, hogwild="table"),
    LearnerEntry(RandomAgent, hogwild="table"),
    LearnerEntry(SarsaAgent, hogwild="table"),
    LearnerEntry(ExpectedSarsaAgent, hogwild="table"),
    LearnerEntry(DoubleQAgent),
    LearnerEntry(DynaQAgent),
    LearnerEntry(PrioritizedSweepingAgent),
    LearnerEntry(LinearQAgent, LINEAR_STORAGE, features=True),
    LearnerEntry(DQNAgent, DQN_STORAGE, needs_torch=True, hogwild="network", features=True),
)}
AGENT_CLASSES: dict[str, Any] = {name: e.cls for name, e in LEARNERS.items()}
assert tuple(LEARNERS) == AGENTS, "config.AGENTS lists the learners in this order"
assert tuple(n for n, e in LEARNERS.items() if e.features) == FUNCTION_AGENTS
assert tuple(n for n, e in LEARNERS.items() if e.hogwild) == HOGWILD_AGENTS


def storage_kinds() -> dict[str, ValuesKind]:
    """Every kind of values a table file may hold, by name: the registered learners' (read
    at each call, so a learner registered later is loadable at once)."""
    return {e.storage.name: e.storage for e in LEARNERS.values()}


def learner_entry(name: str) -> LearnerEntry:
    """The registry's entry for ``name`` (a ``KeyError`` for a name it does not list)."""
    return LEARNERS[name]


def make_agent(name: str, values: LearnedValues | None, config: LearnConfig, env: Any = None, seed: int = 0) -> Learner:
    """The learner ``name`` on ``values`` (``None``: the fresh values its class makes
    for ``env``, a network's initialised from ``seed``). A learner that cannot read
    ``env``'s observation is refused in one line."""
    entry = LEARNERS[name]
    cls = entry.cls
    if env is not None and env.scene.features and not entry.features:
        raise UarmError(
            f'--agent {name} learns a table and cannot read observation = "features" (a float vector); {TABULAR_HINT}'
        )
    if values is None:
        values = cls.initial_values(env, config, seed)
    learner = cls(values, config)
    if env is not None:
        learner.attach_env(env)
    return learner


__all__ = [
    "AGENT_CLASSES", "LEARNERS", "LearnerEntry", "learner_entry", "storage_kinds", "DQNAgent", "DoubleQAgent", "DynaQAgent", "FunctionAgent", "LinearQAgent", "ExpectedSarsaAgent", "PlanningAgent", "PrioritizedSweepingAgent",
    "QLearningAgent", "RandomAgent", "SarsaAgent", "TabularAgent", "UpdateHook", "make_agent",
]
