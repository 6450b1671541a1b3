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

from uarm_tui.numbers import count
from uarm_tui.ui.models.pickmap_model import LayoutMark, PickMap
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


def percent(part: int, whole: int) -> str:
    return f"{100 * part / whole:.0f}%" if whole else "-"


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


def _grid(scene, title: str, groups: dict, width_cells: int) -> list[Line]:
    """One top view of the lattice with a mark at each used position."""
    nx, ny, _ = scene.counts()
    (x0, _), (y0, y1), _ = scene.ranges()
    step = scene.step
    canvas = Canvas(LABEL + (nx - 1) * COLS + 1, ny + 1)
    canvas.text(0, 0, title, "bold")
    for j in range(ny):
        y = y1 - j * step
        canvas.text(0, j + 1, f"{y:+.2f}".replace("0.", "."), "grey62")
        for i in range(nx):
            canvas.put(LABEL + i * COLS, j + 1, "·", "grey42")
    for (x, y), marks in groups.items():
        i, j = round((x - x0) / step), round((y1 - y) / step)
        ch, style = MARKS[grade(marks)]
        canvas.put(LABEL + i * COLS, j + 1, ch, style)
    return canvas.lines()


def draw_pickmap(scene, picks: PickMap | None, width: int, height: int) -> list[Line]:
    if picks is None or not picks.marks:
        return wrap([("pick-from map: not measured yet", "grey50")], width)[:height]
    left = _grid(scene, "object positions", picks.by_object(), width)
    right = _grid(scene, "bin positions", picks.by_bin(), width)
    w = max(len(line) for line in left)
    lines: list[Line] = wrap([(summary(picks), "")], width)  # first: what a short panel must show
    if 2 * w + GAP <= width:
        for a, b in zip(left, right):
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
