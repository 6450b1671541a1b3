"""The strip of recent episodes, coloured as the report's legend: green for a
success using only exploitation, sky blue for a success with some exploration,
red for a failure. Newest at the right."""

from __future__ import annotations

from typing import Sequence

from uarm_tui.ui.models.history import CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE
from uarm_tui.ui.widgets.lines import Line, LinesWidget

COLOURS = {CLEAN_SUCCESS: "green3", EXPLORED_SUCCESS: "deep_sky_blue1", FAILURE: "red3"}
# the legend's words, longest first: the first that fits the width on one line is used
WORDS = (
    {CLEAN_SUCCESS: "success, only exploitation", EXPLORED_SUCCESS: "success with exploration", FAILURE: "failure"},
    {CLEAN_SUCCESS: "success, greedy", EXPLORED_SUCCESS: "success, explored", FAILURE: "failure"},
    {CLEAN_SUCCESS: "greedy", EXPLORED_SUCCESS: "explored", FAILURE: "failure"},
)
ORDER = (CLEAN_SUCCESS, EXPLORED_SUCCESS, FAILURE)


def legend(width: int) -> list[Line]:
    """``█ success, greedy  █ success, explored  █ failure`` in the longest words that fit
    on one line (wrapped, with the shortest words, if even those do not)."""
    for words in WORDS:
        if sum(len(words[o]) + 4 for o in ORDER) - 2 <= width:
            break
    lines = [Line()]
    for o in ORDER:
        item = 2 + len(words[o])
        if len(lines[-1]) and len(lines[-1]) + 2 + item > width:
            lines.append(Line())
        if len(lines[-1]):
            lines[-1].append("  ")
        lines[-1].append("█", COLOURS[o]).append(" " + words[o])
    return lines


def draw_strip(outcomes: Sequence[str], width: int, height: int) -> list[Line]:
    title = "recent episodes (newest right)" if width >= 30 else "recent episodes"
    lines = [Line(title, "bold")]
    key = legend(width)
    rows = max(height - 1 - len(key), 1)
    recent = list(outcomes)[-width * rows :]
    for r in range(rows):
        chunk = recent[r * width : (r + 1) * width]
        line = Line()
        for o in chunk:
            line.append("█", COLOURS[o])
        lines.append(line)
    lines.extend(key)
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
