"""The strip of recent episodes, coloured as the report's legend: green for a
success using only exploitation, sky blue for a success with some exploration,
red for a failure. Newest at the right."""

from __future__ import annotations

from typing import Sequence

from uarm_tui.ui.history import CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE
from uarm_tui.ui.widgets.lines import Line, LinesWidget

COLOURS = {CLEAN_SUCCESS: "green3", EXPLORED_SUCCESS: "deep_sky_blue1", FAILURE: "red3"}
WORDS = {CLEAN_SUCCESS: "success, only exploitation", EXPLORED_SUCCESS: "success with exploration", FAILURE: "failure"}


def draw_strip(outcomes: Sequence[str], width: int, height: int) -> list[Line]:
    lines = [Line("recent episodes (newest right)", "bold")]
    rows = max(height - 2, 1)
    recent = list(outcomes)[-width * rows :]
    for r in range(rows):
        chunk = recent[r * width : (r + 1) * width]
        line = Line()
        for o in chunk:
            line.append("█", COLOURS[o])
        lines.append(line)
    legend = Line()
    for o in (CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE):
        legend.append("█ ", COLOURS[o])
        legend.append(WORDS[o] + "  ")
    lines.append(legend)
    return lines[:height]


class EpisodeStrip(LinesWidget):

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.outcomes: Sequence[str] = ()

    def show(self, outcomes: Sequence[str]) -> None:
        self.outcomes = tuple(outcomes)
        self.redraw()

    def build(self, width: int, height: int) -> list[Line]:
        return draw_strip(self.outcomes, width, height)
