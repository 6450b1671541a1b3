"""Q*, the true optimal values, computed once per scene and discount, off the event
loop and beside training.

Why apart: value iteration asks the exact model about every reachable pair (the
default scene: 589 states, 36,518 pairs, ~15 s of physics on a cold cache); the
training worker keeps training meanwhile. The screens run :meth:`QStarWatch.compute`
in a Textual thread worker (``@work``) and hear ``QStarReady`` when it is done;
the thread only waits: Q* is computed in a process of its own, with its own
environment (``qstar_process.py``: on a thread it held the training worker's GIL
for all that time). Scenes with more state codes than :data:`STATE_LIMIT` are not
attempted: the chart says so instead. For measurement only: no learner reads Q*.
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

    def __init__(self, scene: Any, discount: float, states: int, n_actions: int = 0) -> None:
        self.scene = scene
        self.discount = float(discount)
        self.states, self.n_actions = int(states), int(n_actions)
        self._process: Any = None  # the QStarProcess computing it, while it does
        self.qstar: Any = None
        self.note = "Q* is being computed"
        self._computing = threading.Lock()  # one computation, however many screens ask
        self.attempted = states <= STATE_LIMIT
        if not self.attempted:
            self.note = f"Q* not computed: up to {count(states)} states here (the limit is {count(STATE_LIMIT)})"

    @classmethod
    def of(cls, scene: Any, discount: float, states: int, n_actions: int) -> "QStarWatch":
        """The one watch of ``(scene, discount)`` in this process (not computed yet: see
        :meth:`compute`); ``states`` and ``n_actions``: the scene's state codes
        (``env.codec.n``; an egocentric scene has more observations) and actions, which
        the caller's environment knows (building one here would cost the scene's layout
        checks, seconds on the event loop); they bound the answer's size."""
        key = (scene.digest(), float(discount))
        with _LOCK:
            watch = _WATCHES.get(key)
            if watch is None:
                watch = _WATCHES[key] = cls(scene, discount, int(states), int(n_actions))
        return watch

    @property
    def ready(self) -> bool:
        return self.qstar is not None

    def compute(self) -> "QStarWatch":
        """Compute Q* unless it is known, too large, or failed already; blocks (run it
        in a worker). A second caller waits for the first one's result. Stopped
        (:func:`stop_all`, quitting), it stays unknown: a later call starts again."""
        from uarm_tui.ui.models.qstar_process import QStarProcess, Stopped

        with self._computing:
            if self.ready or not self.attempted or self.note.startswith("Q* failed"):
                return self
            process = QStarProcess(self.scene, self.discount, self.states, self.n_actions)
            with _LOCK:
                self._process = process
            try:
                self.qstar = process.result()  # its own model and world, in its own process
            except Stopped:
                return self
            except Exception as exc:  # shown in the chart; training is unaffected
                self.note = f"Q* failed: {exc}"
                return self
            finally:
                with _LOCK:
                    self._process = None
            self.note = f"Q* of {count(len(self.qstar.index))} reachable states"
        return self

    def stop(self) -> None:
        """End a computation under way (quitting: nobody waits for its answer)."""
        with _LOCK:
            process = self._process
        if process:
            process.stop()


def stop_all() -> None:
    """End every Q* computation of this process (the dashboard quits)."""
    with _LOCK:
        watches = list(_WATCHES.values())
    for watch in watches:
        watch.stop()
