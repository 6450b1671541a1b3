"""Episode metrics for the charts: totals over the whole run, series over a bounded window.

Every finished episode is added (none is dropped), but only the last
``window`` episodes are kept for drawing, so memory stays bounded however long
training runs.
"""

from __future__ import annotations

from collections import deque
from typing import Any, NamedTuple

CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE = "clean", "explored", "failure"


class EpisodeSummary(NamedTuple):
    """What the dashboard keeps of one episode (small: thousands are posted per second;
    a named tuple, immutable like a frozen dataclass but built several times faster)."""

    episode: int
    success: bool
    explorations: int
    reward: float
    actions: int
    epsilon: float
    rule: int
    truncated: bool
    actor: int | None = None  # the parallel actor that played it (None: the learner itself)

    @classmethod
    def of(cls, r: Any) -> "EpisodeSummary":
        return cls(r.episode, r.success, r.explorations, r.reward, r.actions, r.epsilon, r.rule, r.truncated, r.actor)

    @property
    def outcome(self) -> str:
        """The report's legend: success with only exploitation, with some exploration, failure."""
        if not self.success:
            return FAILURE
        return EXPLORED_SUCCESS if self.explorations else CLEAN_SUCCESS


class EpisodeHistory:
    """Totals plus bounded series (reward, actions, rolling success rate, outcome)."""

    def __init__(self, window: int = 500, rolling: int = 100) -> None:
        self.window = window
        self.rolling = rolling
        self.clear()

    def clear(self) -> None:
        self.count = 0
        self.successes = 0
        self.clean_successes = 0
        self.steps = 0
        self.last: EpisodeSummary | None = None
        self.episodes: deque[int] = deque(maxlen=self.window)
        self.rewards: deque[float] = deque(maxlen=self.window)
        self.actions: deque[int] = deque(maxlen=self.window)
        self.success_rate: deque[float] = deque(maxlen=self.window)
        self.outcomes: deque[str] = deque(maxlen=self.window)
        self._recent: deque[bool] = deque(maxlen=self.rolling)
        self._recent_hits = 0

    def add(self, s: EpisodeSummary) -> None:
        self.extend((s,))

    def extend(self, batch: list[EpisodeSummary] | tuple[EpisodeSummary, ...]) -> None:
        """Add a batch; only its last ``window`` episodes reach the series (older ones
        would be pushed out at once) and only the ``rolling`` before them feed the
        rolling rate, so a large batch (full speed) costs the UI thread little."""
        n = len(batch)
        if not n:
            return
        self.count += n
        for s in batch:  # totals: every episode
            if s.success:
                self.successes += 1
                self.clean_successes += not s.explorations
            self.steps += s.actions
        self.last = batch[-1]
        shown = max(0, n - self.window)
        recent, rolling = self._recent, self.rolling
        for s in batch[max(0, shown - rolling):shown]:  # only their part of the rolling rate
            if len(recent) == rolling:
                self._recent_hits -= recent[0]
            recent.append(s.success)
            self._recent_hits += s.success
        for s in batch[shown:]:
            if len(recent) == rolling:
                self._recent_hits -= recent[0]
            recent.append(s.success)
            self._recent_hits += s.success
            self.episodes.append(s.episode)
            self.rewards.append(s.reward)
            self.actions.append(s.actions)
            self.success_rate.append(self._recent_hits / len(recent))
            self.outcomes.append(s.outcome)
