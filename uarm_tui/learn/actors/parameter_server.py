"""The parameter server of actor-learners on Ray, and what travels to and from it.

Each actor-learner pushes the rows it changed with the rows as it last pulled them;
the server adds the differences (exact for one actor-learner) and answers with the
rows changed since that actor-learner's last pull (docs/ray-hogwild.md).
"""

from __future__ import annotations

import dataclasses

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
class Reply:
    """An actor-learner's answer to K episodes: their results in order, its push, and the
    work it took (CPU and wall seconds, physics, simulated transitions for the others)."""

    results: list[EpisodeResult]
    push: Rows
    cpu: float
    busy: float
    physics: int
    simulated: bytes = b""
    duplicated: int = 0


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
        merged = np.where(new == base, g, np.where(g == base, new, g + (new - base)))
        for s, row in zip(states, merged.tolist()):
            rows[s] = row
        for j, c in enumerate(self._changed):
            if j != actor:
                c.update(states)
        # someone else's difference is in it: the pusher hears of the sum
        self._changed[actor].update(push.states[np.any(merged != new, axis=1)].tolist())

    def pull(self, actor: int) -> Rows:
        """The rows changed since ``actor``'s last pull (then none are)."""
        changed = self._changed[actor]
        payload = self.table.published(changed)
        changed.clear()
        return rows_of(payload, self.table.n_actions)

    def restarted(self, actor: int) -> None:
        """``actor`` starts again from the whole table: it lacks nothing."""
        self._changed[actor].clear()


class TrackedQTable(QTable):
    """A plain Q-table that notes every row handed out for writing (what a push sends)."""

    def __init__(self, n_states: int, n_actions: int, q_init: float) -> None:
        super().__init__(n_states, n_actions, q_init)
        self.touched: set[int] = set()

    def row(self, obs: int) -> list[float]:
        self.touched.add(obs)
        return super().row(obs)
