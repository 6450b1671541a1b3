"""A sparse Q-table: rows exist only for states that were actually visited.

Why it is built so: docs/architecture.md, "Module notes", ``learn/qtable.py``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from uarm_tui.learn.values import ValuesKind

KIND = "qtable"


class QTable:
    kind = KIND
    publishes_changes = True  # a publication carries the changed rows alone
    blocked = None  # a table chooses among every action (the report's)

    def __init__(self, n_states: int, n_actions: int, q_init: float = 0.0) -> None:
        self.n_states = n_states
        self.n_actions = n_actions
        self.q_init = float(q_init)
        self.rows: dict[int, list[float]] = {}

    def __len__(self) -> int:
        return len(self.rows)

    # --- for the learners ------------------------------------------------------------
    def row(self, obs: int) -> list[float]:
        """The row of ``obs``, created at ``q_init`` on first visit (for learning)."""
        r = self.rows.get(obs)
        if r is None:
            r = self.rows[obs] = [self.q_init] * self.n_actions
        return r

    def move_towards(self, obs: int, action: int, target: float, rate: float) -> tuple[float, float]:
        """``Q[obs, action] += rate * (target - Q[obs, action])`` (the row created on first
        visit); returns the old and the new value. One cell: a shared table writes it in place."""
        row = self.row(obs)
        old = row[action]
        row[action] = new = old + rate * (target - old)
        return old, new

    def values(self, obs: int) -> list[float]:
        """The Q-values of ``obs`` without creating a row."""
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

    # --- LearnedValues ---------------------------------------------------------------
    def action_values(self, obs: int) -> np.ndarray:
        return np.array(self.values(obs), dtype=np.float64)

    def greedy_action(self, obs: int) -> int:
        return self.greedy(obs)

    def has_values(self, obs: int) -> bool:
        return obs in self.rows

    def to_arrays(self) -> dict[str, np.ndarray]:
        """``states``: the sorted visited observations (little-endian int64);
        ``values``: their rows (little-endian float64, one row per state)."""
        states = np.array(self.visited(), dtype="<i8")
        values = np.array([self.rows[s] for s in states.tolist()], dtype="<f8").reshape(len(states), self.n_actions)
        return {"states": states, "values": values}

    def manifest_fields(self) -> dict[str, Any]:
        return {"n_states": int(self.n_states), "n_actions": int(self.n_actions), "q_init": float(self.q_init)}

    @classmethod
    def from_arrays(cls, n_states: int, n_actions: int, q_init: float, states: np.ndarray, values: np.ndarray) -> "QTable":
        t = cls(n_states, n_actions, q_init)
        for s, row in zip(states.tolist(), values.tolist()):
            t.rows[int(s)] = [float(v) for v in row]
        return t

    # --- PublishedValues: for parallel actors --------------------------------------
    def published(self, changed: "set[int] | None") -> dict[int, list[float]]:
        """The rows of ``changed`` (all rows: ``None``), copied."""
        rows = self.rows
        keys = rows if changed is None else changed
        return {s: list(rows[s]) for s in keys if s in rows}

    def receive(self, payload: dict[int, list[float]]) -> None:
        self.rows.update(payload)

    def copy(self) -> "QTable":
        t = QTable(self.n_states, self.n_actions, self.q_init)
        t.rows = {s: list(r) for s, r in self.rows.items()}
        return t

    def __eq__(self, other: object) -> bool:
        return isinstance(other, QTable) and self.rows == other.rows and self.n_actions == other.n_actions


def _check(manifest: Mapping[str, Any], shapes: Mapping[str, tuple[int, ...]], n_states: int, n_actions: int) -> str | None:
    (rows,) = shapes["states"]
    if shapes["values"] != (rows, n_actions):
        return f"values has shape {shapes['values']}, expected ({rows}, {n_actions})"
    if rows > n_states:
        return f"{rows} rows, more than the scene's {n_states} states"
    return None


def _load(arrays: Mapping[str, np.ndarray], manifest: Mapping[str, Any], n_states: int, n_actions: int) -> QTable:
    states, values = arrays["states"], arrays["values"]
    if states.size and (states[0] < 0 or states[-1] >= n_states or np.any(np.diff(states) <= 0)):
        raise ValueError(f"states must be distinct observations in [0, {n_states}), sorted")
    if not np.all(np.isfinite(values)):
        raise ValueError("values contain NaN or infinity")
    return QTable.from_arrays(n_states, n_actions, float(manifest["q_init"]), states, values)


STORAGE = ValuesKind(KIND, {"states": ("<i8", 1), "values": ("<f8", 2)}, _check, _load)  # listed by the registry
