"""A learner's values, seen through one protocol, whatever holds them.

Everything that reads what a learner has learnt (the heatmap, the distance to
Q*, the Q-values a replay records and ``replay --verify`` re-reads, the greedy
checks, ``test``, storage, the race, the pick-from map) goes through
:class:`LearnedValues`, so a learner whose values are not a table (a network)
plugs into every one of them without a special case. A Q-table
(:class:`~uarm_tui.learn.qtable.QTable`, kind ``"qtable"``) is the first kind.

An observation is whatever the environment hands the learner: an ``int`` for
the tabular scenes, a float vector for a learner that approximates.

Saving: ``to_arrays()`` gives the arrays a table file stores and
``manifest_fields()`` the facts beside them; a :class:`ValuesKind` registered
under the values' ``kind`` validates and rebuilds them, so storage dispatches a
loader by the kind its manifest names (absent: ``"qtable"``, which keeps every
table file written before kinds existed, and the shipped one, byte-identical).
"""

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

    @property
    def n_actions(self) -> int: ...

    def action_values(self, obs: Any) -> np.ndarray:
        """The value of each action in ``obs``: float64, shape ``(n_actions,)``, the
        reader's own copy (never a view of live values)."""
        ...

    def greedy_action(self, obs: Any) -> int:
        """The test policy's action: the highest value, ties to the lowest action."""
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


