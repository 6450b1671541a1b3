"""The best value of many observations at once: the heatmap's position view.

Why batched: a network answers each call with a forward pass (about 40 us of
Python and torch, whatever its size), and the position view reads every lattice
cell (224 on the default scene), so cell by cell its numbers cost about 9 ms of
the training worker per frame; one pass over all of them costs about 0.1 ms.
A table has nothing to batch: its rows are read one by one, as before.
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence, runtime_checkable

import numpy as np

from uarm_tui.learn.values import LearnedValues, choice_values


@runtime_checkable
class BatchedValues(Protocol):
    """Values that answer many observations in one call (a network's ``batch_values``)."""

    def batch_values(self, observations: np.ndarray) -> np.ndarray:
        """``action_values`` of each row of ``observations`` (float64, one row each)."""
        ...


def best_values(values: LearnedValues, observations: Sequence[Any]) -> list[float | None]:
    """``max_a Q`` of each observation; None where nothing was learnt (``has_values``
    false). Batched values answer in one call: equal to the one-state pass within
    float32 rounding (a batch is summed in another order), not bit for bit."""
    learnt = [values.has_values(o) for o in observations]
    skip = values.blocked  # [learn.network] skip_blocked: the best of the moves that can be made
    if observations and isinstance(values, BatchedValues):
        rows = np.stack([np.asarray(o, dtype=np.float64) for o in observations])
        q = values.batch_values(rows)
        best = (q if skip is None else np.where(skip(rows.astype(np.float32)), -np.inf, q)).max(axis=1)
        return [float(b) if k else None for b, k in zip(best, learnt)]
    return [float(choice_values(values, o).max()) if k else None for o, k in zip(observations, learnt)]
