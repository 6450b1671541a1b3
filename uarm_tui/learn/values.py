"""A learner's values, seen through one protocol, whatever holds them.

Why it is built so: docs/architecture.md, "Module notes", ``learn/values.py``."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

DEFAULT_KIND = "qtable"  # the kind of a manifest that names none


@runtime_checkable
class LearnedValues(Protocol):
    """What every reader of a learner's values needs (and nothing else)."""

    kind: str  # names the ValuesKind that loads these values back
    # the moves every choice leaves out in a state (the function learners' [learn.network]
    # skip_blocked: the env's blocked_actions, a boolean per action), or None: none is
    blocked: Callable[[Any], np.ndarray] | None

    @property
    def n_actions(self) -> int: ...

    def action_values(self, obs: Any) -> np.ndarray:
        """The value of each action in ``obs``: float64, shape ``(n_actions,)``, the
        reader's own copy (never a view of live values)."""
        ...

    def greedy_action(self, obs: Any) -> int:
        """The test policy's action: the highest value, ties to the lowest action
        (among the actions ``blocked`` leaves)."""
        ...

    def has_values(self, obs: Any) -> bool:
        """Has anything been learnt for ``obs`` (a table: the row was visited)?"""
        ...

    def __len__(self) -> int:
        """How many observations it holds learnt values for (a table: visited rows);
        reported as ``visited_states``."""
        ...

    def copy(self) -> "LearnedValues":
        """An independent snapshot (the dashboard saves the values an episode began with)."""
        ...

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays a table file stores, by member name, in a fixed order (the
        file's checksum is over their bytes in this order)."""
        ...

    def manifest_fields(self) -> dict[str, Any]:
        """JSON facts saved in the manifest beside the arrays; ``n_states`` and
        ``n_actions`` (the scene's) are required of every kind."""
        ...


def choice_values(values: LearnedValues, obs: Any) -> np.ndarray:
    """``values.action_values(obs)`` as every choice reads them: each move
    ``values.blocked`` leaves out at minus infinity (a table's: unchanged)."""
    q = values.action_values(obs)
    return q if values.blocked is None else np.where(values.blocked(obs), -np.inf, q)


@runtime_checkable
class PublishedValues(Protocol):
    """What parallel actors need: the learner publishes what changed, an actor's
    copy takes it in. The payload is plain data (picklable), and a copy that takes
    every publication in order acts exactly as the learner's values would."""

    # True: ``published(changed)`` sends the observations in ``changed`` alone (a
    # table's rows), so the learner's side keeps track of what changed; False: every
    # publication is everything (a network's weights), whatever ``changed`` says
    publishes_changes: bool

    def published(self, changed: "set[Any] | None") -> Any:
        """What an actor's copy needs to catch up: the values of the observations in
        ``changed`` (a table's updated rows), or everything (``None``; a network
        always sends its weights)."""
        ...

    def receive(self, payload: Any) -> None:
        """Take in a payload of :meth:`published` (from the learner's values)."""
        ...


@runtime_checkable
class SharedValues(LearnedValues, PublishedValues, Protocol):
    """A learner's values: read by everyone, published to parallel actors."""


@dataclasses.dataclass(frozen=True)
class ValuesKind:
    """How storage validates and rebuilds one kind of values (the registry lists each
    learner's, ``learn/agents/__init__.py``: nothing registers itself on import).

    ``name``: the ``kind`` of the values it loads (a manifest's ``values_kind``). ``members``: array name -> (dtype, number of dimensions), checked from the
    ``.npy`` headers before anything is read. ``check(manifest, shapes, n_states,
    n_actions)``: the shapes (still unread) against the manifest and the scene,
    returning the problem in a few words, or None. ``load(arrays, manifest,
    n_states, n_actions)``: the values; raises ``ValueError(problem)`` for content
    it refuses (storage names the file)."""

    name: str
    members: Mapping[str, tuple[str, int]]
    check: Callable[[Mapping[str, Any], Mapping[str, tuple[int, ...]], int, int], "str | None"]
    load: Callable[[Mapping[str, np.ndarray], Mapping[str, Any], int, int], LearnedValues]


