"""Several series over episodes on one chart, one colour each, with a legend:
the race screen's shared curves.

Each column covers the same range of episodes for every series and shows the
mean of a series' values in it as a dot at its height (``•``; where two series
meet, the later one's colour). The y axis is labelled with its minimum and
maximum, the x axis with the first and last episode.
"""

from __future__ import annotations

from typing import Sequence

from uarm_tui.numbers import count
from uarm_tui.ui.widgets.chart import AXIS, _label, value_range
from uarm_tui.ui.widgets.lines import Line, LinesWidget, wrap

COLOURS = ("bold cyan", "bold magenta", "bold yellow", "bold green")

Series = tuple[str, Sequence[int], Sequence[float]]  # name, episodes, values


def draw_multichart(title: str, series: Sequence[Series], width: int, height: int, lo: float | None = None, hi: float | None = None, empty: str = "(no episodes yet)") -> list[Line]:
    lines = [Line(title, "bold")]
    legend = wrap([(f"• {name}", COLOURS[i % len(COLOURS)]) for i, (name, _, _) in enumerate(series)], width)
    points = [(e, v) for _, eps, vals in series for e, v in zip(eps, vals)]
    if not points:
        return (lines + legend + wrap([(empty, "grey50")], width))[:height]  # a long note wraps, never cut
    rows = max(height - 2 - len(legend), 1)
    plot_w = max(width - AXIS, 1)
    first, last = min(e for e, _ in points), max(e for e, _ in points)
    lo, hi = value_range([v for _, v in points], lo, hi)
    span = max(last - first + 1, 1)
    cols = min(plot_w, span)
    grid = [[(" ", "")] * cols for _ in range(rows)]
    for i, (_, eps, vals) in enumerate(series):
        sums = [0.0] * cols
        ns = [0] * cols
        for e, v in zip(eps, vals):
            j = min((e - first) * cols // span, cols - 1)
            sums[j] += v
            ns[j] += 1
        for j in range(cols):
            if ns[j]:
                level = (min(max(sums[j] / ns[j], lo), hi) - lo) / (hi - lo)
                r = rows - 1 - min(int(level * rows), rows - 1)
                grid[r][j] = ("•", COLOURS[i % len(COLOURS)])
    for r in range(rows):
        label = _label(hi) if r == 0 else (_label(lo) if r == rows - 1 else "")
        line = Line(label.rjust(AXIS - 1)[: AXIS - 1] + "┤", "grey62")
        for ch, style in grid[r]:
            line.append(ch, style)
        lines.append(line)
    a, b = f"ep {count(first)}", f"ep {count(last)}"
    lines.append(Line(" " * (AXIS - 1) + "└" + a + " " * max(1, cols - len(a) - len(b)) + b, "grey62"))
    return (lines + legend)[:height]


class MultiChart(LinesWidget):
    def __init__(self, title: str, lo: float | None = None, hi: float | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        self.title, self.lo, self.hi = title, lo, hi
        self.series: tuple[Series, ...] = ()
        self.empty = "(no episodes yet)"

    def show(self, series: Sequence[Series], empty: str | None = None) -> None:
        self.series = tuple((n, tuple(e), tuple(v)) for n, e, v in series)
        self.empty = empty or "(no episodes yet)"
        self.redraw()

    def build(self, width: int, height: int) -> list[Line]:
        return draw_multichart(self.title, self.series, width, height, self.lo, self.hi, self.empty)
