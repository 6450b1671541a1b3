"""The heatmap's cell vocabulary: numbers that fit a cell, the red-yellow-green scale and
where a cell landed; shared by the grid and the compass layouts."""

from __future__ import annotations

import dataclasses

from uarm_tui.ui.models.heatmap_model import HeatmapData
from uarm_tui.ui.widgets.lines import Line, wrap

GAP = 2
CELL_WIDTHS = (6, 5, 4)
SCALE_STEPS = 6
LOW, MID, HIGH = (190, 40, 40), (215, 190, 60), (40, 170, 80)
UNSEEN = "grey42"


def fmt(v: float, width: int) -> str:
    """``v`` in at most ``width`` characters, as precise as fits."""
    for digits in (2, 1, 0):
        s = f"{v:.{digits}f}"
        if s in ("-0", "-0.0", "-0.00"):
            s = s[1:]
        if len(s) <= width:
            return s.rjust(width)
    return ("+" if v > 0 else "-").rjust(width, "9")[:width]


def colour(v: float, lo: float, hi: float) -> str:
    """A red-yellow-green background style for ``v`` in ``[lo, hi]``."""
    t = 0.5 if hi <= lo else (v - lo) / (hi - lo)
    a, b, u = (LOW, MID, t * 2) if t < 0.5 else (MID, HIGH, t * 2 - 1)
    r, g, bl = (round(x + (y - x) * u) for x, y in zip(a, b))
    return f"black on #{r:02x}{g:02x}{bl:02x}"


@dataclasses.dataclass(frozen=True)
class CellBox:
    """Where a cell landed: line ``y``, columns ``x0`` to ``x1`` (exclusive), the cell's ``key``."""

    y: int
    x0: int
    x1: int
    key: int


def header_lines(data: HeatmapData, width: int, titled: bool) -> list[Line]:
    """The title (``titled``) and the note, folded to ``width``."""
    lines: list[Line] = wrap([(data.title, "bold")], width) if titled else []
    if data.note:
        lines += wrap([(data.note, "grey62")], width)
    return lines


UNSEEN_NOTE = "  · not visited"


def scale_line(lo: float, hi: float, cw: int, any_values: bool, unseen: bool = False, width: int = 10**6) -> Line:
    """The colour scale with its numbers: one block per step, labelled with the step's
    value; as many steps as fit the width (at least the two ends), then the note
    about unvisited cells where there are any."""
    line = Line("scale ")
    if not any_values:
        line.append("(no visited state)", UNSEEN)
        return line
    w = max(cw, 5)
    note = UNSEEN_NOTE if unseen else ""
    room = (width - len(line) - len(note)) // (w + 1)
    if room < 2 and note:
        note, room = "", (width - len(line)) // (w + 1)
    steps = 1 if hi <= lo else max(2, min(SCALE_STEPS, room))
    for i in range(steps):
        v = lo + (hi - lo) * i / max(steps - 1, 1)
        line.append(fmt(v, w) + " ", colour(v, lo, hi))
    line.append(note, UNSEEN)
    return line
