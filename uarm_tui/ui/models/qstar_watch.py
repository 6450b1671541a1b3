"""Q*, the true optimal values, computed once per scene and discount on a thread of
its own, so that neither the event loop nor training waits for it.

Why its own thread and environment: value iteration asks the exact model about
every reachable pair (the default scene: 589 states, 36,518 pairs, ~15 s of
physics on a cold cache); the training worker keeps training meanwhile, and the
Pymunk world of its environment is never shared between threads. Scenes with
more state codes than :data:`STATE_LIMIT` are not attempted: the
chart says so instead. For measurement only: no learner reads Q*.
"""

from __future__ import annotations

import threading
from typing import Any

from uarm_tui.numbers import count

STATE_LIMIT = 50_000  # state codes; more, and Q* is not computed

_LOCK = threading.Lock()
_WATCHES: dict[tuple[str, float], "QStarWatch"] = {}


class QStarWatch:
    """One scene's Q* under one discount: ``qstar`` once ready, ``note`` says how it goes."""

    def __init__(self, scene: Any, discount: float) -> None:
        self.scene = scene
        self.discount = float(discount)
        self.qstar: Any = None
        self.note = "Q* is being computed"
        self._thread: threading.Thread | None = None

    @classmethod
    def of(cls, scene: Any, discount: float) -> "QStarWatch":
        """The one watch of ``(scene, discount)`` in this process, started."""
        key = (scene.digest(), float(discount))
        with _LOCK:
            watch = _WATCHES.get(key)
            if watch is None:
                watch = _WATCHES[key] = cls(scene, discount)
                watch._start()
        return watch

    @property
    def ready(self) -> bool:
        return self.qstar is not None

    def _start(self) -> None:
        from uarm_tui.sim.factory import PickPlaceEnv

        env = PickPlaceEnv(self.scene)  # its own model: a Pymunk world is not shared between threads
        states = int(env.codec.n)  # Q* is over state codes (an egocentric scene has more observations than states)
        if states > STATE_LIMIT:
            self.note = f"Q* not computed: up to {count(states)} states here (the limit is {count(STATE_LIMIT)})"
            return
        self._thread = threading.Thread(target=self._compute, args=(env,), name="qstar", daemon=True)
        self._thread.start()

    def _compute(self, env: Any) -> None:
        from uarm_tui.learn.qstar import QStar

        try:
            self.qstar = QStar.compute(env, self.discount)
        except Exception as exc:  # shown in the chart; training is unaffected
            self.note = f"Q* failed: {exc}"
            return
        self.note = f"Q* of {count(len(self.qstar.index))} reachable states"

    def join(self, timeout: float | None = None) -> None:
        """Wait for the computation (tests)."""
        if self._thread is not None:
            self._thread.join(timeout)
