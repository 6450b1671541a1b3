"""The learners, by name: the registry (``LEARNERS``) and ``make_agent(name, values, config)``.

The one place that names a learner (tests/test_learner_names.py); light on purpose: a learner's
class and storage kind load on first use, so the CLI's parser reads the names without numpy."""

from __future__ import annotations

import dataclasses
import importlib
from typing import TYPE_CHECKING, Any

from uarm_tui.errors import UarmError

if TYPE_CHECKING:
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.learner import Learner
    from uarm_tui.learn.values import LearnedValues, ValuesKind

TABLE = "uarm_tui.learn.qtable:STORAGE"
DEFAULT_LEARNER = "qlearning"  # a new run's learner (the report's), and the one file names leave out
DEFAULT_FEATURE_LEARNER = "dqn"  # a new run's on observation = "features", which no table reads


@dataclasses.dataclass(frozen=True)
class LearnerEntry:
    """One learner, by name: its class and what the rest of the project may ask of it
    without looking at the name (docs/architecture.md, "The learner seam"). ``where`` and
    ``storage_at`` are the objects or ``"module:attribute"``, imported on first use."""

    name: str
    where: Any  # the class (initial_values(env, config, seed), cls(values, config)) or "module:Class"
    storage_at: Any = TABLE  # the ValuesKind that checks and loads its table files, or "module:NAME"
    needs_torch: bool = False  # its values are a torch network: a worker imports torch first
    hogwild: str | None = None  # how actor-learners share its values ("table", "network"), None: they cannot
    features: bool = False  # reads the feature observation (a float vector), not a table's integer views
    raced: bool = False  # ticked at first in the dashboard's race picker

    @property
    def cls(self) -> Any:
        return _load(self.where)

    @property
    def storage(self) -> "ValuesKind":
        return _load(self.storage_at)


def _load(ref: Any) -> Any:
    if not isinstance(ref, str):
        return ref
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


_AGENTS = "uarm_tui.learn.agents."
LEARNERS: dict[str, LearnerEntry] = {e.name: e for e in (
    LearnerEntry("qlearning", _AGENTS + "qlearning:QLearningAgent", hogwild="table", raced=True),
    LearnerEntry("random", _AGENTS + "qlearning:RandomAgent", hogwild="table"),
    LearnerEntry("sarsa", _AGENTS + "sarsa:SarsaAgent", hogwild="table", raced=True),
    LearnerEntry("expected-sarsa", _AGENTS + "sarsa:ExpectedSarsaAgent", hogwild="table"),
    LearnerEntry("double-q", _AGENTS + "double_q:DoubleQAgent"),
    LearnerEntry("dyna-q", _AGENTS + "planning:DynaQAgent", raced=True),
    LearnerEntry("prioritized-sweeping", _AGENTS + "planning:PrioritizedSweepingAgent"),
    LearnerEntry("linear-q", _AGENTS + "linear_q:LinearQAgent", "uarm_tui.learn.function_values:LINEAR_STORAGE",
                 features=True, raced=True),
    LearnerEntry("dqn", _AGENTS + "dqn:DQNAgent", "uarm_tui.learn.function_values:DQN_STORAGE", needs_torch=True,
                 hogwild="network", features=True, raced=True),
)}


def register_learner(entry: LearnerEntry) -> None:
    """Add a learner at run time (the tests' toy learner; in the product only an actor's
    process calls it, with the entry its ``ActorSpec`` carries). Registering the same
    entry again does nothing; another under a known name is refused."""
    known = LEARNERS.get(entry.name)
    if known is not None and known != entry:
        raise UarmError(f"a learner named {entry.name} is already registered")
    LEARNERS[entry.name] = entry


def learner_names() -> tuple[str, ...]:
    """Every learner's name, in the registry's order (the CLI's choices, the dashboard's list)."""
    return tuple(LEARNERS)


def function_learners() -> tuple[str, ...]:
    """The learners over the feature observation (no table)."""
    return tuple(n for n, e in LEARNERS.items() if e.features)


def tabular_learners() -> tuple[str, ...]:
    """The learners that read a table's integer views (every observation but the features)."""
    return tuple(n for n, e in LEARNERS.items() if not e.features)


def learners_for(features: bool) -> tuple[str, ...]:
    """The learners that read a scene's observation."""
    return function_learners() if features else tabular_learners()


def hogwild_learners() -> tuple[str, ...]:
    """The learners whose values are all they share: a table that is all they know, or a network's weights."""
    return tuple(n for n, e in LEARNERS.items() if e.hogwild)


def raced_learners() -> tuple[str, ...]:
    """The learners the dashboard's race picker ticks at first (of those the scene allows)."""
    return tuple(n for n, e in LEARNERS.items() if e.raced)


def default_learner(features: bool) -> str:
    """The learner of a new run when none is named."""
    return DEFAULT_FEATURE_LEARNER if features else DEFAULT_LEARNER


def storage_kinds() -> dict[str, "ValuesKind"]:
    """Every kind of values a table file may hold, by name: the registered learners' (read
    at each call, so a learner registered later is loadable at once)."""
    return {e.storage.name: e.storage for e in LEARNERS.values()}


def learner_entry(name: str) -> LearnerEntry:
    """The registry's entry for ``name`` (a ``KeyError`` for a name it does not list)."""
    return LEARNERS[name]


def make_agent(name: str, values: "LearnedValues | None", config: "LearnConfig", env: Any = None, seed: int = 0) -> "Learner":
    """The learner ``name`` on ``values`` (``None``: the fresh values its class makes for
    ``env``, a network's initialised from ``seed``). A learner that cannot read ``env``'s
    observation is refused in one line."""
    entry = LEARNERS[name]
    cls = entry.cls
    if env is not None and env.scene.features and not entry.features:
        raise UarmError(
            f'--agent {name} learns a table and cannot read observation = "features" (a float vector); '
            f"learners that accept it: {', '.join(function_learners())}"
        )
    if values is None:
        values = cls.initial_values(env, config, seed)
    learner = cls(values, config)
    if env is not None:
        learner.attach_env(env)
    return learner


_CLASSES = {
    "TabularAgent": "base", "UpdateHook": "base", "DoubleQAgent": "double_q", "DQNAgent": "dqn",
    "FunctionAgent": "function_base", "LinearQAgent": "linear_q", "DynaQAgent": "planning",
    "PlanningAgent": "planning", "PrioritizedSweepingAgent": "planning", "QLearningAgent": "qlearning",
    "RandomAgent": "qlearning", "ExpectedSarsaAgent": "sarsa", "SarsaAgent": "sarsa",
}


def __getattr__(attr: str) -> Any:
    """The learner classes, imported when first asked for (``from uarm_tui.learn.agents import DQNAgent``)."""
    if attr in _CLASSES:
        return getattr(importlib.import_module(_AGENTS + _CLASSES[attr]), attr)
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


__all__ = [
    "DEFAULT_FEATURE_LEARNER", "DEFAULT_LEARNER", "LEARNERS", "LearnerEntry", "default_learner", "function_learners",
    "hogwild_learners", "learner_entry", "learner_names", "learners_for", "make_agent", "raced_learners",
    "register_learner", "storage_kinds", "tabular_learners", *_CLASSES,
]
