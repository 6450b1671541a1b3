"""The pick-from map: for every object position (left) and every bin position
(right) of the scene's start layouts, whether the greedy policy succeeds from
there and whether it does so in that layout's optimum, over the lattice's top
view. What the arm has learned, and where it still fails.

A position stands for every layout that uses it (an object position is paired
with each bin position that leaves it clear): ``✓`` optimal in all of them,
``+`` succeeds in all, some not optimally, ``!`` fails in some, ``✕`` fails in
all; ``·`` is a lattice point no layout uses.
"""

from __future__ import annotations

import itertools

from uarm_tui.numbers import count
from uarm_tui.ui.models.pickmap_model import LayoutMark, PickMap, percent  # noqa: F401  (percent: the race reads it here)
from uarm_tui.ui.widgets.pickmap_density import draw_uniform
from uarm_tui.ui.widgets.lines import Canvas, Line, LinesWidget, wrap

MARKS = {
    "optimal": ("✓", "bold black on green3"),
    "success": ("+", "bold black on yellow3"),
    "some": ("!", "bold white on dark_orange3"),
    "fails": ("✕", "bold white on red3"),
}
LEGEND = [("✓ optimal", MARKS["optimal"][1]), ("+ succeeds", MARKS["success"][1]), ("! fails in some", MARKS["some"][1]), ("✕ fails", MARKS["fails"][1])]
COLS = 3  # characters per lattice step across
LABEL = 5  # "-.10 "
GAP = 3


def grade(marks: tuple[LayoutMark, ...]) -> str:
    """One position's word for all its layouts (a key of :data:`MARKS`)."""
    if all(m.optimal for m in marks):
        return "optimal"
    if all(m.success for m in marks):
        return "success"
    return "fails" if not any(m.success for m in marks) else "some"


def summary(picks: PickMap) -> str:
    n = len(picks.marks)
    line = (
        f"{count(n)} layout{'s' if n != 1 else ''}: greedy succeeds on {count(picks.successes)} ({percent(picks.successes, n)}), "
        f"optimal on {count(picks.optimal)} ({percent(picks.optimal, n)}) · after episode {count(picks.episode)}"
    )
    held = picks.held_out_marks()
    if held:
        won = sum(m.success for m in held)
        line += f" · held out (never trained on): {count(won)} of {count(len(held))} succeed ({percent(won, len(held))})"
    return line


def _axis(v: float) -> str:
    return f"{v:+.2f}".replace("0.", ".")


def _points(values: list[float], step: float) -> list[float]:
    """A regular row of coordinates through ``values``: the lattice step, or the
    finer spacing that the values keep (bins stand between lattice points)."""
    distinct = sorted({round(v, 6) for v in values})
    gaps = [round(b - a, 6) for a, b in zip(distinct, distinct[1:])]
    d = min([step, *gaps])
    n = round((distinct[-1] - distinct[0]) / d)
    return [distinct[0] + i * d for i in range(n + 1)]


def _grid(title: str, xs: list[float], ys: list[float], groups: dict) -> list[Line]:
    """A top view with a mark at each used position: one column per x of ``xs``,
    one row per y of ``ys`` (highest first), each mark at its own position's cell,
    the x axis labelled under it (the first label starts at the first column, the
    last ends at the last; a short row spreads out so the two never touch)."""
    cols = COLS if len(xs) < 2 else max(COLS, -(-(2 * len(_axis(0))) // (len(xs) - 1)))
    span = (len(xs) - 1) * cols
    canvas = Canvas(max(LABEL + span + 1, LABEL + len(_axis(0)), len(title)), len(ys) + 2)
    canvas.text(0, 0, title, "bold")
    for j, y in enumerate(reversed(ys)):
        canvas.text(0, j + 1, _axis(y), "grey62")
        for i in range(len(xs)):
            canvas.put(LABEL + i * cols, j + 1, "·", "grey42")
    for (x, y), marks in groups.items():
        i = min(range(len(xs)), key=lambda k: abs(xs[k] - x))
        j = min(range(len(ys)), key=lambda k: abs(ys[-1 - k] - y))
        ch, style = MARKS[grade(marks)]
        canvas.put(LABEL + i * cols, j + 1, ch, style)
    bottom = len(ys) + 1
    canvas.text(LABEL, bottom, _axis(xs[0]), "grey62")
    if len(xs) > 1:
        canvas.text(LABEL + span - 3, bottom, _axis(xs[-1]), "grey62")
    return canvas.lines()


def _maps(scene, picks: PickMap) -> tuple[list[Line], list[Line]]:
    """The object positions over the lattice; the bin positions over their own
    grid (they stand between lattice points, so a lattice column would misplace them)."""
    nx, ny, _ = scene.counts()
    (x0, _), (y0, _), _ = scene.ranges()
    step = scene.step
    lattice_x = [x0 + i * step for i in range(nx)]
    lattice_y = [y0 + j * step for j in range(ny)]
    bins = picks.by_bin()
    left = _grid("object positions", lattice_x, lattice_y, picks.by_object())
    right = _grid("bin positions", _points([x for x, _ in bins], step), _points([y for _, y in bins], step), bins)
    return left, right


def draw_pickmap(scene, picks: PickMap | None, width: int, height: int) -> list[Line]:
    if picks is None or not picks.marks:
        return wrap([("pick-from map: not measured yet", "grey50")], width)[:height]
    if picks.check_sample is not None:  # continuous layouts: a density, not a mark per layout
        return draw_uniform(picks, width, height)
    left, right = _maps(scene, picks)
    w = max(len(line) for line in left)
    lines: list[Line] = wrap([(summary(picks), "")], width)  # first: what a short panel must show
    if w + GAP + max(len(line) for line in right) <= width:
        for a, b in itertools.zip_longest(left, right, fillvalue=Line()):
            line = Line()
            for text, style in a.runs:
                line.append(text, style)
            line.append(" " * (w - len(a) + GAP))
            for text, style in b.runs:
                line.append(text, style)
            lines.append(line)
    else:
        lines += left + right
    lines += wrap([(text, style) for text, style in LEGEND], width)
    failing = [m for m in picks.marks if not m.optimal][:3]
    for m in failing:
        how = f"{count(m.actions)} actions (optimum {count(m.least_actions)})" if m.success else "fails"
        lines += wrap([(f"layout {m.index}: object ({m.object[0]:+.2f}, {m.object[1]:+.2f}) bin ({m.bin[0]:+.2f}, {m.bin[1]:+.2f}): {how}", "grey62")], width)
    return lines[:height]


class PickMapView(LinesWidget):
    """Shows the newest :class:`PickMap` (frozen, from the worker)."""

    def __init__(self, scene, **kwargs) -> None:
        super().__init__(**kwargs)
        self.scene = scene
        self.picks: PickMap | None = None

    def show(self, picks: PickMap | None) -> None:
        if picks is not self.picks:
            self.picks = picks
            self.redraw()

    def build(self, width: int, height: int) -> list[Line]:
        return draw_pickmap(self.scene, self.picks, width, height)
