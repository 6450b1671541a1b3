"""n-step returns for a replayed learner: each stored transition carries the next n rewards.

A reward reaches the start of the path n times faster than with one-step
targets (Sutton 1988; Rainbow, Hessel et al. 2018, uses n = 3 without
importance correction, as here). ``n = 1`` stores the one-step transition unchanged.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from typing import Any


@dataclasses.dataclass(frozen=True)
class NStepTransition:
    """``(obs, action)`` then ``steps`` rewards summed with discounting (``reward``), ending at
    ``next_obs``; ``terminated``: the episode ended there (no bootstrap). The target is
    ``reward + discount ** steps * (1 - terminated) * max Q(next_obs)``."""

    obs: Any
    action: int
    reward: float
    next_obs: Any
    terminated: bool
    steps: int


class NStepReturns:
    """Turns one episode's steps into n-step transitions, in the order the steps came."""

    def __init__(self, n: int, discount: float) -> None:
        if n < 1:
            raise ValueError(f"n-step returns need n >= 1, got {n}")
        self.n = n
        self.discount = discount
        self._pending: deque[tuple[Any, int, float]] = deque()  # (obs, action, reward) not yet emitted

    def add(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> list[NStepTransition]:
        """One step; the transitions now complete (all pending ones when the episode terminated)."""
        self._pending.append((obs, action, reward))
        if terminated:
            return self._drain(next_obs, terminated=True)
        if len(self._pending) == self.n:
            return [self._emit(next_obs, False)]
        return []

    def end_episode(self, last_next_obs: Any) -> list[NStepTransition]:
        """The episode stopped without terminating (truncated): the rest bootstrap from where it stopped."""
        return self._drain(last_next_obs, terminated=False)

    @property
    def pending(self) -> int:
        return len(self._pending)

    def _drain(self, next_obs: Any, terminated: bool) -> list[NStepTransition]:
        out = []
        while self._pending:
            out.append(self._emit(next_obs, terminated))
        return out

    def _emit(self, next_obs: Any, terminated: bool) -> NStepTransition:
        steps = len(self._pending)
        ret, factor = 0.0, 1.0
        for _, _, r in self._pending:
            ret += factor * r
            factor *= self.discount
        obs, action, _ = self._pending.popleft()
        return NStepTransition(obs, action, ret, next_obs, terminated, steps)
