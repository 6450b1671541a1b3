"""Key latency probe shared by the dashboard benchmarks.

Wraps the training screen's heatmap-view action and the heatmap's line builder
to time a key press from sending it (through the terminal driver, the path of
real input and of ``pilot.press``) to (a) its handler running and (b) the
heatmap having been redrawn with the new view.
"""

from __future__ import annotations

import asyncio
import time

from textual import events

from uarm_tui.ui.widgets.heatmap import Heatmap

TIMEOUT = 5.0  # s: a press that never arrives counts as this long


class KeyProbe:
    def __init__(self, app) -> None:
        self.app = app
        screen = app.screen
        heat = screen.query_one(Heatmap)
        self.marks: dict[str, float | None] = {"handler": None, "drawn": None}
        view, build = screen.action_view, heat.build

        def timed_view() -> None:
            self.marks["handler"] = time.perf_counter()
            view()

        def timed_build(width: int, height: int):
            lines = build(width, height)
            if self.marks["handler"] is not None and self.marks["drawn"] is None:
                self.marks["drawn"] = time.perf_counter()
            return lines

        screen.action_view = timed_view
        heat.build = timed_build

    async def press(self) -> tuple[float, float]:
        """Seconds from sending ``v`` to its handler, and to the redrawn heatmap."""
        self.marks["handler"] = self.marks["drawn"] = None
        sent = time.perf_counter()
        self.app._driver.send_message(events.Key("v", "v"))
        while self.marks["drawn"] is None and time.perf_counter() - sent < TIMEOUT:
            await asyncio.sleep(0.001)
        return (self.marks["handler"] or sent + TIMEOUT) - sent, (self.marks["drawn"] or sent + TIMEOUT) - sent
