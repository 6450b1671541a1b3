"""Episodes and steps per second over the last second or so of wall time."""

from __future__ import annotations

import time
from collections import deque


class RateMeter:
    def __init__(self, window: float = 1.5, clock=time.perf_counter) -> None:
        self.window = window
        self.clock = clock
        self._marks: deque[tuple[float, int, int]] = deque()

    def reset(self) -> None:
        self._marks.clear()

    def add(self, episodes: int, steps: int) -> None:
        now = self.clock()
        self._marks.append((now, episodes, steps))
        while len(self._marks) > 2 and now - self._marks[1][0] > self.window:
            self._marks.popleft()

    def rates(self) -> tuple[float, float] | None:
        """``(episodes/s, steps/s)``; None until two batches have arrived."""
        if len(self._marks) < 2:
            return None
        t0, e0, s0 = self._marks[0]
        t1, e1, s1 = self._marks[-1]
        if t1 <= t0:
            return None
        return (e1 - e0) / (t1 - t0), (s1 - s0) / (t1 - t0)
