"""The animation pace, seconds per move: one set of steps for training and replays."""

from __future__ import annotations

PACES = (0.05, 0.1, 0.2, 0.4, 0.8, 1.6)  # seconds per animated move (training) or step (replays)
DEFAULT_PACE = 0.4


def next_pace(current: float, direction: int) -> float:
    """The step ``direction`` (+1 slower, -1 faster) away from the step nearest ``current``, clamped."""
    i = min(range(len(PACES)), key=lambda k: abs(PACES[k] - current))
    return PACES[max(0, min(len(PACES) - 1, i + direction))]
