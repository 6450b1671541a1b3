"""A sparse Q-table: rows exist only for states that were actually visited.

The report's dense table (every state x every action) took 290 MB; visited
states of the default scene number in the low thousands. Rows are plain Python
lists because the learning loop touches one value at a time, where lists beat
numpy scalars several times over; :meth:`to_arrays` gives numpy for saving and
for the dashboard.
"""

from __future__ import annotations

import numpy as np


class QTable:
    def __init__(self, n_states: int, n_actions: int, q_init: float = 0.0) -> None:
        self.n_states = n_states
        self.n_actions = n_actions
        self.q_init = float(q_init)
        self.rows: dict[int, list[float]] = {}

    def __len__(self) -> int:
        return len(self.rows)

    def row(self, obs: int) -> list[float]:
        """The row of ``obs``, created at ``q_init`` on first visit (for learning)."""
        r = self.rows.get(obs)
        if r is None:
            r = self.rows[obs] = [self.q_init] * self.n_actions
        return r

    def values(self, obs: int) -> list[float]:
        """The Q-values of ``obs`` without creating a row (for inspection)."""
        r = self.rows.get(obs)
        return list(r) if r is not None else [self.q_init] * self.n_actions

    def best_value(self, obs: int) -> float:
        r = self.rows.get(obs)
        return max(r) if r is not None else self.q_init

    def greedy(self, obs: int) -> int:
        """The first action with the highest value (ties: lowest index)."""
        r = self.rows.get(obs)
        if r is None:
            return 0
        return r.index(max(r))

    def visited(self) -> list[int]:
        return sorted(self.rows)

    def to_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(states, values)``: sorted visited observations and their rows."""
        states = np.array(self.visited(), dtype=np.int64)
        values = np.array([self.rows[s] for s in states.tolist()], dtype=np.float64).reshape(len(states), self.n_actions)
        return states, values

    @classmethod
    def from_arrays(cls, n_states: int, n_actions: int, q_init: float, states: np.ndarray, values: np.ndarray) -> "QTable":
        t = cls(n_states, n_actions, q_init)
        for s, row in zip(states.tolist(), values.tolist()):
            t.rows[int(s)] = [float(v) for v in row]
        return t

    def copy(self) -> "QTable":
        t = QTable(self.n_states, self.n_actions, self.q_init)
        t.rows = {s: list(r) for s, r in self.rows.items()}
        return t

    def __eq__(self, other: object) -> bool:
        return isinstance(other, QTable) and self.rows == other.rows and self.n_actions == other.n_actions
