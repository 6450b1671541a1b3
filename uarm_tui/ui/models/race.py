"""The learner race: 2 to 4 :class:`~uarm_tui.learn.run.TrainingRun` objects on
the same scene and seed, each with its own environment, driven round-robin (one
episode each in turn) by one worker thread.

Why one thread and one shared scene model: the environments then share the
exact transition cache (a physics result computed for one learner serves all),
and no Pymunk world is ever touched by two threads. Like the training session,
the worker only publishes frozen data (:class:`LaneUpdate`), at most
``frame_hz`` times a second; the screen only flips flags. No textual import.

The race is always serial: with ``[learn] actors`` > 1 each lane would start
actor processes of its own (4 lanes of N), and the lanes' shared model and
round-robin turns are what make it a fair race; so its lanes train with
``actors = 1`` whatever the dashboard's setting (the race screen says so).
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from typing import Any, Callable

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import Progress, RunState
from uarm_tui.ui.models.commanded import Commanded
from uarm_tui.numbers import count
from uarm_tui.ui.models.history import EpisodeSummary
from uarm_tui.ui.models.pickmap_model import PickMap, pick_map
from uarm_tui.ui.models.session import DISTANCE_EVERY, DISTANCE_KEPT, MAP_INTERVAL


@dataclasses.dataclass(frozen=True)
class LaneUpdate:
    """One learner's news since the last update (frozen, built on the worker)."""

    lane: int
    name: str
    batch: tuple[EpisodeSummary, ...]
    progress: Progress
    picks: PickMap | None
    distances: tuple[tuple[int, float], ...]
    stopped: str  # why this learner no longer trains ("" while it does)


class _Lane:
    def __init__(self, index: int, name: str, env: Any, learn: LearnConfig, seed: int) -> None:
        self.index, self.name, self.env = index, name, env
        self.run = TrainingRun(env, RunState(learn, seed, name))
        self.batch: list[EpisodeSummary] = []
        self.distances: deque[tuple[int, float]] = deque(maxlen=DISTANCE_KEPT)
        self.picks: PickMap | None = None
        self.stopped = ""

    def update(self) -> LaneUpdate:
        batch, self.batch = tuple(self.batch), []
        p = dataclasses.replace(self.run.progress)
        return LaneUpdate(self.index, self.name, batch, p, self.picks, tuple(self.distances), self.stopped)


class RaceSession(Commanded):
    """``publish(updates)`` receives a tuple of :class:`LaneUpdate`, one per learner."""

    def __init__(
        self, make_env: Callable[[], Any], learn: LearnConfig, seed: int, names: tuple[str, ...],
        qstar: Any = None, frame_hz: float = 15.0,
    ) -> None:
        self.learn = learn = serial(learn)
        self.seed = seed
        self.qstar = qstar  # a QStarWatch, or None
        self.lanes = [_Lane(i, name, make_env(), learn, seed) for i, name in enumerate(names)]
        self.frame_interval = 1.0 / frame_hz
        Commanded.__init__(self)
        self.running = False
        self._want_rounds = 0
        self._closing = False

    # --- from the UI thread --------------------------------------------------------
    def toggle(self) -> bool:
        self._set(running=not self.running)
        return self.running

    def step_rounds(self, n: int = 1) -> None:
        """Run ``n`` rounds (an episode per learner each), then rest."""
        with self._cond:
            self._want_rounds += n
            self._cond.notify_all()

    @property
    def busy(self) -> bool:
        return self.running or self._want_rounds > 0

    def close(self) -> None:
        self._set(_closing=True, running=False)

    # --- the worker ------------------------------------------------------------------
    def run(self, publish: Callable[[tuple[LaneUpdate, ...]], None]) -> None:
        optima = self.lanes[0].run.optima  # one scene, one set of layouts: solved once, shared by every lane
        for lane in self.lanes:
            lane.run.share_optima(optima)
            lane.picks = pick_map(lane.run)
        publish(tuple(lane.update() for lane in self.lanes))
        picks_at = time.perf_counter()
        while True:
            with self._cond:
                while not (self._closing or self.running or self._want_rounds):
                    self._cond.wait()
                if self._closing:
                    return
            deadline = time.perf_counter() + self.frame_interval
            while (self.running or self._want_rounds) and not self._closing and time.perf_counter() < deadline:
                ran = self._round()
                if self._want_rounds:
                    with self._cond:
                        self._want_rounds -= 1
                if not ran:
                    self._set(running=False, _want_rounds=0)
                    break
            resting = not (self.running or self._want_rounds)
            if resting or time.perf_counter() - picks_at >= MAP_INTERVAL:  # exact whenever the race rests
                for lane in self.lanes:
                    lane.picks = pick_map(lane.run)
                picks_at = time.perf_counter()
            publish(tuple(lane.update() for lane in self.lanes))

    def _round(self) -> bool:
        """One episode for each learner still training; False when none is."""
        ran = False
        for lane in self.lanes:
            if lane.stopped:
                continue
            r, stop = lane.run.run_one()
            ran = True
            lane.batch.append(EpisodeSummary.of(r))
            self._sample(lane, r.episode)
            if stop is not None:  # the run's one stop decision (the stopping rule, max_episodes)
                lane.stopped = f"{stop.replace('_', ' ')} at episode {count(r.episode)}"
        return ran

    def _sample(self, lane: _Lane, episode: int) -> None:
        if self.qstar is None or not self.qstar.ready or episode % DISTANCE_EVERY:
            return
        from uarm_tui.learn.qstar import distance

        lane.distances.append((episode, distance(lane.run.values, lane.env, self.learn.discount, self.qstar.qstar)))


def serial(learn: LearnConfig) -> LearnConfig:
    """The settings a race lane trains with: those given, without parallel actors."""
    return learn if learn.actors == 1 else dataclasses.replace(learn, actors=1)
