"""The parameter server of actor-learners on Ray, and what travels to and from it.

Each actor-learner pushes the rows it changed (a network's: all its online weights)
with them as it last pulled them; the server adds the differences (exact for one
actor-learner) and answers with what changed since that actor-learner's last pull
(docs/ray-hogwild.md).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from uarm_tui.learn.episode import EpisodeResult
from uarm_tui.learn.qtable import QTable


# --- what travels -------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Rows:
    """Rows of a Q-table as arrays: ``states`` (int64), ``values`` (float64, one row per
    state) and, for a push, ``base``: the rows as last pulled (what the difference is from)."""

    states: np.ndarray
    values: np.ndarray
    base: np.ndarray | None = None

    @property
    def nbytes(self) -> int:
        return int(self.states.nbytes + self.values.nbytes + (0 if self.base is None else self.base.nbytes))

    def __len__(self) -> int:
        return len(self.states)


def rows_of(payload: dict[int, list[float]], n_actions: int, base: dict[int, list[float]] | None = None) -> Rows:
    states = sorted(payload)
    values = np.array([payload[s] for s in states], dtype="<f8").reshape(len(states), n_actions)
    b = None if base is None else np.array([base[s] for s in states], dtype="<f8").reshape(len(states), n_actions)
    return Rows(np.array(states, dtype="<i8"), values, b)


@dataclasses.dataclass(frozen=True)
class Weights:
    """A network's online weights, flat float32 (empty: nothing changed), and for a push
    ``base``: the weights as last pulled."""

    values: np.ndarray
    base: np.ndarray | None = None

    @property
    def nbytes(self) -> int:
        return int(self.values.nbytes + (0 if self.base is None else self.base.nbytes))

    def __len__(self) -> int:
        """How many weights it changes (a pull: how many it carries)."""
        if self.base is None:
            return len(self.values)
        return int(np.count_nonzero(self.values != self.base))


@dataclasses.dataclass(frozen=True)
class Reply:
    """An actor-learner's answer to K episodes: their results in order, its push, and the
    work it took (CPU and wall seconds, physics, simulated transitions for the others)."""

    results: list[EpisodeResult]
    push: "Rows | Weights"
    cpu: float
    busy: float
    physics: int
    simulated: bytes = b""
    duplicated: int = 0
    learnt_from: list = dataclasses.field(default_factory=list)  # a network's: states new to this actor-learner


# --- the parameter server -----------------------------------------------------------------------
class ParameterServer:
    """The global table, and per actor-learner the rows changed since its last pull."""

    def __init__(self, table: QTable, n: int) -> None:
        self.table = table
        self._changed: list[set[int]] = [set() for _ in range(n)]

    def merge(self, actor: int, push: Rows) -> None:
        """Add ``push``'s differences (a value nobody changed since the pull: set exactly).
        In arrays: per row, the cost of a few list-to-array copies, not of a Python loop per pair."""
        if not len(push):
            return
        rows, blank = self.table.rows, [self.table.q_init] * self.table.n_actions
        states = push.states.tolist()
        g = np.array([rows.get(s, blank) for s in states], dtype="<f8").reshape(push.values.shape)
        new, base = push.values, push.base
        assert base is not None
        out = merged(g, new, base)
        for s, row in zip(states, out.tolist()):
            rows[s] = row
        for j, c in enumerate(self._changed):
            if j != actor:
                c.update(states)
        # someone else's difference is in it: the pusher hears of the sum
        self._changed[actor].update(push.states[np.any(out != new, axis=1)].tolist())

    def pull(self, actor: int) -> Rows:
        """The rows changed since ``actor``'s last pull (then none are)."""
        changed = self._changed[actor]
        payload = self.table.published(changed)
        changed.clear()
        return rows_of(payload, self.table.n_actions)

    def restarted(self, actor: int) -> None:
        """``actor`` starts again from the whole table: it lacks nothing."""
        self._changed[actor].clear()

    def note_learnt(self, keys: list) -> None:
        """A table's rows say what was learnt from: nothing to count."""


def merged(server: np.ndarray, new: np.ndarray, base: np.ndarray) -> np.ndarray:
    """The server's values plus a push's differences: a value the pusher did not change stays
    the server's, one nobody else changed since the pull is the pusher's exactly."""
    return np.where(new == base, server, np.where(server == base, new, server + (new - base)))


class NetworkServer:
    """The global network (the run's learner's online weights), and per actor-learner
    whether it lacks a change (then its pull carries every weight)."""

    def __init__(self, values: Any, n: int) -> None:
        self.table = values  # what the run's process saves and checks, as ParameterServer's
        self._stale = [False] * n
        self.learnt: set[bytes] = set()

    def merge(self, actor: int, push: Weights) -> None:
        assert push.base is not None
        new = merged(self.table.published(), push.values, push.base)
        self.table.receive(new)
        for j in range(len(self._stale)):
            if j != actor:
                self._stale[j] = True
        self._stale[actor] = self._stale[actor] or bool(np.any(new != push.values))

    def pull(self, actor: int) -> Weights:
        stale, self._stale[actor] = self._stale[actor], False
        return Weights(self.table.published() if stale else np.zeros(0, dtype="<f4"))

    def restarted(self, actor: int) -> None:
        self._stale[actor] = False

    def note_learnt(self, keys: list) -> None:
        self.learnt.update(keys)
        self.table.learnt_from = len(self.learnt)


class TrackedQTable(QTable):
    """A plain Q-table that notes every row handed out for writing (what a push sends)."""

    def __init__(self, n_states: int, n_actions: int, q_init: float) -> None:
        super().__init__(n_states, n_actions, q_init)
        self.touched: set[int] = set()

    def row(self, obs: int) -> list[float]:
        self.touched.add(obs)
        return super().row(obs)
