"""What the training session measures on its worker between episodes: the pick-from map
and the distance to Q* (a part of :class:`~uarm_tui.ui.models.session.TrainingSession`)."""

from __future__ import annotations

import time
from collections import deque
from typing import TYPE_CHECKING, Any, Callable

from uarm_tui.ui.models.pickmap_model import DensityCounter, PickMap, pick_map

if TYPE_CHECKING:
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import TrainingRun

MAP_INTERVAL = 0.5  # s: the pick-from map (every layout tried greedily) at most this often
MAP_SHARE = 0.2  # ... and while training, at most this share of the worker's time (a uniform scene's 60 check
# layouts with dqn took 0.3-0.6 s a map on the shared machine: every 0.5 s, about half the time went to it)
DISTANCE_EVERY = 10  # episodes between measurements of the distance to Q*
DISTANCE_KEPT = 50  # measurements kept: the charts' last 500 episodes


class Measures:
    """The session's measurements, started anew with each run it installs."""

    env: Any
    run_: "TrainingRun"
    learn: "LearnConfig"
    measure_qstar: bool
    ask: Callable[..., None]

    def _start_measures(self) -> None:
        """No map or distance yet; a Q* watch for this run's discount (if Q* is measured here)."""
        self.qstar = None
        if self.measure_qstar:
            from uarm_tui.ui.models.qstar_watch import QStarWatch

            self.qstar = QStarWatch.of(self.env.scene, self.learn.discount, self.env.codec.n, self.env.action_space.n)
        self._distances: deque[tuple[int, float]] = deque(maxlen=DISTANCE_KEPT)
        self._picks: PickMap | None = None
        self._picks_at = 0.0  # when the last map was done
        self._picks_cost = 0.0  # s it took
        # a uniform scene: this run's drawn training episodes by position (the map's density), from now on
        self._density = DensityCounter(self.env.scene) if self.env.scene.layout.uniform else None

    def _count_drawn(self, result: Any) -> None:
        """Count a training episode's drawn layout in the map's density (a uniform scene)."""
        if self._density is not None:
            self._density.add(result)

    def _refresh_map(self, force: bool = False) -> None:
        """The pick-from map, at most every MAP_INTERVAL seconds and at most MAP_SHARE of the
        time (at once when ``force``d: training rests, or after a switch)."""
        now = time.perf_counter()
        wait = max(MAP_INTERVAL, self._picks_cost * (1 - MAP_SHARE) / MAP_SHARE)
        if force or self._picks is None or now - self._picks_at >= wait:
            self._picks = pick_map(self.run_, None if self._density is None else self._density.frozen())
            self._picks_at = time.perf_counter()
            self._picks_cost = self._picks_at - now

    def _sample_distance(self, episode: int, now: bool = False) -> None:
        """Every DISTANCE_EVERY episodes (``now``: at once, e.g. when Q* has just become ready)."""
        if self.qstar is None or not self.qstar.ready or (episode % DISTANCE_EVERY and not now):
            return
        if self._distances and self._distances[-1][0] == episode:
            return  # measured already
        from uarm_tui.learn.qstar import distance

        self._distances.append((episode, distance(self.run_.values, self.env, self.learn.discount, self.qstar.qstar)))

    def measure_distance(self, answer: Callable[[tuple[tuple[int, float], ...]], None]) -> None:
        """Measure the distance to Q* at the next safe point, whatever the episode count
        (Q* just became ready: a paused run charts it without training on);
        ``answer`` gets every sample so far, on the worker."""

        def measure(run: "TrainingRun") -> tuple[tuple[int, float], ...]:
            self._sample_distance(run.progress.episodes, now=True)
            return tuple(self._distances)

        self.ask(measure, answer)

    def qstar_note(self) -> str:
        if self.qstar is None:
            return "distance to Q* not measured here"
        return "" if self.qstar.ready else self.qstar.note
