"""The heatmap of a position or absolute-action state: panels of cells, one per level, in
the most readable form that fits the space (docs/dashboard.md)."""

from __future__ import annotations

import dataclasses
import re

from uarm_tui.ui.models.heatmap_model import COMPASS, HeatCell, HeatmapData
from uarm_tui.ui.widgets.heat_compass import compass_layout
from uarm_tui.ui.widgets.heat_style import CELL_WIDTHS, GAP, UNSEEN, CellBox, colour, fmt, header_lines, scale_line
from uarm_tui.ui.widgets.lines import Line, wrap


@dataclasses.dataclass(frozen=True)
class _Form:
    """One way to draw the grid: cell width, level names above or beside their
    rows, numbers in the cells or only colours (the cursor line gives the value)."""

    cw: int
    beside: bool  # the level's name left of its first row, instead of a line above
    numbers: bool

    def panel_width(self, n_cols: int, label: int) -> int:
        return n_cols * self.cw + (label if self.beside else 0)


FORMS = tuple(_Form(cw, beside, True) for beside in (False, True) for cw in CELL_WIDTHS) + tuple(
    _Form(cw, beside, False) for cw in (2, 1) for beside in (False, True)
)


def _short_title(title: str) -> str:
    """``z.02`` from ``z=0.02``: a level's name beside its rows."""
    return re.sub(r"=(-?)0\.", r"\1.", title)


def layout(data: HeatmapData, width: int, cursor: int | None, height: int | None = None, titled: bool = True) -> tuple[list[Line], list[CellBox]]:
    """The heatmap's lines and where each cell landed (for the cursor and the mouse).

    The most readable form that fits ``width`` x ``height``: numbers in cells as
    wide as fit (level names above, then beside their rows to save lines), then
    coloured cells with only the marks (the cursor line gives the value); where
    even that is too tall, the levels around the cursor's with a line saying
    which levels show and how to reach the others. ``titled``: the title is the
    first line (else the panel's border shows it)."""
    if data.shape == COMPASS:
        return compass_layout(data, width, cursor, titled)
    header = header_lines(data, width, titled)
    n_cols = max((len(p.rows[0]) for p in data.panels if p.rows), default=1)
    n_rows = max((len(p.rows) for p in data.panels), default=0)
    label = max((len(_short_title(p.title)) for p in data.panels), default=0) + 1
    fixed = len(header) + bool(data.extras) + 1  # the header, the grip actions, the scale

    def per_row(form: _Form) -> int:
        return max(1, min(len(data.panels), (width + GAP) // (form.panel_width(n_cols, label) + GAP), 3 if form.numbers else 99))

    def tall(form: _Form) -> int:
        groups = -(-len(data.panels) // per_row(form))
        return fixed + groups * (n_rows + (0 if form.beside else 1))

    fitting = [f for f in FORMS if f.panel_width(n_cols, label) <= width or f is FORMS[-1]]
    if height is None:
        form = _widest_numbers(fitting, per_row)
        return _grid_lines(data, header, form, per_row(form), label, cursor, width, range(len(data.panels)))
    for form in fitting:
        if tall(form) <= height:
            return _grid_lines(data, header, form, per_row(form), label, cursor, width, range(len(data.panels)))
    def room(form: _Form) -> int:  # rows of panels that fit beside the line naming the levels shown
        return max(1, (height - fixed - 2) // (n_rows + (0 if form.beside else 1)))

    form = max(reversed(fitting), key=lambda f: min(room(f) * per_row(f), len(data.panels)))  # the most levels
    k = per_row(form)
    groups = -(-len(data.panels) // k)
    room = room(form)
    def group_of(key: int | None) -> int | None:
        return next((i // k for i, p in enumerate(data.panels) for row in p.rows for c in row if c.key == key), None)

    here = group_of(cursor) or 0
    gripper = group_of(data.current)
    if gripper is not None and abs(gripper - here) < room:  # the gripper's own level too, where both fit
        here = (here + gripper) // 2
    first = min(max(here - room // 2, 0), max(groups - room, 0))
    shown = range(first * k, min((first + room) * k, len(data.panels)))
    return _grid_lines(data, header, form, k, label, cursor, width, shown)


def _widest_numbers(forms: list[_Form], per_row) -> _Form:
    """Without a height: the widest number cells that fit as many panels a row (up to 3)."""
    numbers = [f for f in forms if f.numbers and not f.beside] or forms
    target = max(per_row(f) for f in numbers)
    return next(f for f in numbers if per_row(f) >= target)


def _grid_lines(
    data: HeatmapData, header: list[Line], form: _Form, per_row: int, label: int, cursor: int | None, width: int,
    shown: range,
) -> tuple[list[Line], list[CellBox]]:
    rng = data.value_range()
    lo, hi = rng if rng else (0.0, 0.0)
    cw = form.cw
    lines = list(header)
    boxes: list[CellBox] = []

    def cell_text(c: HeatCell, w: int, numbers: bool = True) -> tuple[str, str]:
        mark = "*" if c.key == data.best else (">" if c.key == data.chosen else ("@" if c.key == data.current else " "))
        if c.value is None:
            body, style = (mark.strip() + "·").rjust(w)[-w:], UNSEEN  # a mark next to its own dot
        elif numbers:
            body, style = mark + fmt(c.value, w - 1), colour(c.value, lo, hi)
        else:
            body, style = mark.ljust(w), colour(c.value, lo, hi)
        if c.key == cursor:
            style += " bold reverse"
        return body, style

    panels = [data.panels[i] for i in shown]
    for start in range(0, len(panels), per_row):
        group = panels[start : start + per_row]
        if not form.beside:
            title = Line()
            for i, p in enumerate(group):
                pw = len(p.rows[0]) * cw if p.rows else 0
                name = p.title if len(p.title) <= pw else _short_title(p.title)
                title.append(name[:pw].ljust(pw) + (" " * GAP if i < len(group) - 1 else ""), "bold")
            lines.append(title)
        for r in range(max(len(p.rows) for p in group)):
            line = Line()
            x = 0
            for i, p in enumerate(group):
                if form.beside:
                    name = _short_title(p.title) if r == 0 else ""
                    line.append(name.ljust(label), "bold")
                    x += label
                for c in p.rows[r] if r < len(p.rows) else ():
                    body, style = cell_text(c, cw, form.numbers)
                    boxes.append(CellBox(len(lines), x, x + cw, c.key))
                    line.append(body, style)
                    x += cw
                if i < len(group) - 1:
                    line.append(" " * GAP)
                    x += GAP
            lines.append(line)
    if len(shown) < len(data.panels):
        names = [_short_title(data.panels[i].title) for i in (shown[0], shown[-1], 0, len(data.panels) - 1)]
        lines += wrap([(f"levels {names[0]}–{names[1]} of {names[2]}–{names[3]}", "bold"), ("↑↓ past the edge: the others", "grey62")], width)
    if data.extras:
        line = Line()
        x = 0
        for c in data.extras:
            name = c.label + " "
            line.append(name)
            x += len(name)
            body, style = cell_text(c, max(cw, 6))
            boxes.append(CellBox(len(lines), x, x + len(body), c.key))
            line.append(body, style)
            line.append("   ")
            x += len(body) + 3
        lines.append(line)
    unseen = any(c.value is None for c in data.cells())
    lines.append(scale_line(lo, hi, cw, rng is not None, unseen, width))
    return lines, boxes
