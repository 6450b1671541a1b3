"""The training screen's Q* timing: Q* computed off the event loop, then the distance to it
measured at once (a part of :class:`~.training.TrainingScreen`)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Callable

from textual import on, work
from textual.screen import Screen

from uarm_tui.ui.messages import DistanceMeasured, QStarReady

if TYPE_CHECKING:
    from uarm_tui.ui.models.live_frame import LiveFrame
    from uarm_tui.ui.models.session import TrainingSession


class TrainingQStar(Screen):
    """Charts the distance to Q* as soon as Q* is known."""

    session: "TrainingSession"
    frame: "LiveFrame"  # TrainingPanels': setting it hands it to the panels

    _redraw: Callable[..., None]  # TrainingPanels'

    def _watch_qstar(self) -> None:
        """Chart the distance to Q* as soon as it is known (now, if it is already)."""
        watch = self.session.qstar
        if watch is None:
            return
        if watch.ready:
            self._qstar_ready()
        elif watch.attempted:
            self._compute_qstar(watch)

    @work(thread=True, group="qstar")
    def _compute_qstar(self, watch) -> None:
        watch.compute()
        self.post_message(QStarReady())

    @on(QStarReady)
    def _qstar_ready(self, message: QStarReady | None = None) -> None:
        """Measure at once, so a paused run (or one that stopped meanwhile) charts it too."""
        self.session.measure_distance(lambda distances: self.post_message(DistanceMeasured(distances)))

    @on(DistanceMeasured)
    def _distance_measured(self, message: DistanceMeasured) -> None:
        if len(message.distances) > len(self.frame.distances) or not self.frame.distances:
            self.frame = dataclasses.replace(self.frame, distances=message.distances, qstar_note=self.session.qstar_note())
        self._redraw(force=True)  # the charts panel is stale if the distances changed
