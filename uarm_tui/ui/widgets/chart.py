"""A small bar chart over episodes, with a labelled y axis (min, max) and x axis
(first and last episode), readable without a legend.

Each column is the mean of the episodes it covers (the window is resampled to
the width), drawn from the bottom in eighth blocks; values below zero are red.
"""

from __future__ import annotations

from typing import Sequence

from uarm_tui.numbers import count
from uarm_tui.ui.widgets.lines import Line, LinesWidget, wrap

BLOCKS = " ▁▂▃▄▅▆▇█"
AXIS = 7  # width of the y labels plus the axis line


def _label(v: float) -> str:
    """A y label in at most 6 characters: ``12``, ``0.45``, ``-43``, ``12,345``, ``123k``."""
    if abs(v) >= 100_000:
        return f"{v / 1000:,.0f}k"
    if abs(v) >= 1000 or v == int(v):
        return count(round(v))
    return f"{v:.2f}" if abs(v) < 10 else f"{v:.1f}"


def resample(values: Sequence[float], width: int) -> list[float]:
    """Bucket means so that ``len(out) <= width``."""
    n = len(values)
    if n <= width:
        return [float(v) for v in values]
    out = []
    for i in range(width):
        a, b = i * n // width, (i + 1) * n // width
        chunk = values[a:b] if b > a else values[a : a + 1]
        out.append(sum(chunk) / len(chunk))
    return out


SAME = 5e-3  # values closer than this look the same on a label with two decimals


def value_range(values: Sequence[float], lo: float | None, hi: float | None) -> tuple[float, float]:
    """The y axis: ``lo``/``hi`` where fixed, else the values' own. A constant series
    draws full columns at its value (every episode +12), except at the floor (a
    distance of 0 where ``lo`` = 0, or any 0): zero is drawn as zero, empty columns
    over a ``0`` floor, never full ones that would read as a maximum."""
    floor = lo
    lo = min(values) if lo is None else lo
    hi = max(values) if hi is None else hi
    if hi - lo > SAME * max(1.0, abs(hi)):
        return lo, hi
    # no span a label can show (a distance of 1e-12 over a 0 floor reads "0.00"): constant
    if abs(hi) <= SAME or (floor is not None and hi <= floor + SAME):
        return lo, lo + max(abs(lo), 1.0)
    return hi - max(abs(hi), 1.0), hi


def draw_chart(
    title: str,
    episodes: Sequence[int],
    values: Sequence[float],
    width: int,
    height: int,
    lo: float | None = None,
    hi: float | None = None,
    unit: str = "",
    empty: str = "(no episodes yet)",
) -> list[Line]:
    """Title line, ``height - 2`` plot rows with y labels, and an x axis line; in
    fewer than 5 lines the episodes go on the title line instead of an axis, so
    that a chart of 4 lines keeps 3 plot rows (a top, a middle and a bottom) and
    one of 3 lines keeps its top and bottom labels."""
    vals = list(values)
    last = f"  last {_label(vals[-1])}{unit}" if vals else ""
    short = 3 <= height < 5 and bool(vals)  # no x axis line: its episodes on the title line
    span = f"  ep {count(episodes[0])}–ep {count(episodes[-1])}" if short else ""
    heading = next((t for t in (f"{title}{last}{span}", f"{title}{span}") if len(t) <= width), f"{title}{last}")
    lines = [Line(heading, "bold")]
    rows = max(height - 1 if short else height - 2, 1)
    plot_w = max(width - AXIS, 1)
    if not vals:
        lines += wrap([(empty, "grey50")], width)  # a long note (why no Q*) wraps, never cut
        return lines[:height]
    lo, hi = value_range(vals, lo, hi)
    cols = resample(vals, plot_w)
    grid = [[" "] * len(cols) for _ in range(rows)]
    styles = []
    for j, v in enumerate(cols):
        level = (min(max(v, lo), hi) - lo) / (hi - lo) * rows * 8
        full, part = divmod(int(round(level)), 8)
        for r in range(rows):
            k = rows - 1 - r  # 0 = bottom row
            grid[r][j] = "█" if k < full else (BLOCKS[part] if k == full else " ")
        styles.append("red" if v < 0 else "green")
    zero_row = rows - 1 - int((0 - lo) / (hi - lo) * rows) if lo < 0 < hi else None
    for r in range(rows):
        label = _label(hi) if r == 0 else (_label(lo) if r == rows - 1 else ("0" if r == zero_row else ""))
        line = Line(label.rjust(AXIS - 1)[: AXIS - 1] + ("┼" if r == zero_row else "┤"), "grey62")
        for j, ch in enumerate(grid[r]):
            line.append(ch, styles[j])
        lines.append(line)
    if short:
        return lines[:height]
    first, end = f"ep {count(episodes[0])}", f"ep {count(episodes[-1])}" if episodes[-1] != episodes[0] else ""
    axis = " " * (AXIS - 1) + "└" + first + " " * max(1, len(cols) - len(first) - len(end)) + end
    lines.append(Line(axis, "grey62"))
    return lines[:height]


class EpisodeChart(LinesWidget):
    """One series over the recent episodes; ``show`` replaces the data."""


    def __init__(self, title: str, lo: float | None = None, hi: float | None = None, unit: str = "", **kwargs) -> None:
        super().__init__(**kwargs)
        self.title = title
        self.lo, self.hi, self.unit = lo, hi, unit
        self.episodes: Sequence[int] = ()
        self.values: Sequence[float] = ()
        self.empty = "(no episodes yet)"

    def show(self, episodes: Sequence[int], values: Sequence[float], empty: str | None = None) -> None:
        """``empty``: what to say while there are no values (default: no episodes yet)."""
        self.episodes, self.values = tuple(episodes), tuple(values)
        self.empty = empty or "(no episodes yet)"
        self.redraw()

    def build(self, width: int, height: int) -> list[Line]:
        return draw_chart(self.title, self.episodes, self.values, width, height, self.lo, self.hi, self.unit, self.empty)
