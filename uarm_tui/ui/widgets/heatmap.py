"""The Q-table heatmap: panels of coloured cells with their numbers, a colour
scale, markers for the greedy choice, and a cursor that shows a cell's exact value.

Draws a :class:`~uarm_tui.ui.models.heatmap_model.HeatmapData` in the space it
has, never scrolled: wider cells and more panels per row when there is room,
level names beside their rows or coloured cells without numbers when there is
not, and as a last resort the levels around the cursor with a line naming the
rest. Markers:
``*`` greedy action / best position, ``>`` action taken (replays), ``@`` the
gripper's own cell (position view). Arrow keys (or shift+arrows, for screens
where plain arrows step) and the mouse move the cursor.
"""

from __future__ import annotations

import dataclasses
import re

from rich.cells import cell_len
from textual.binding import Binding
from textual.geometry import Region
from textual.message import Message
from textual.widgets import Static

from uarm_tui.ui.models.heatmap_model import COMPASS, POSITIONS, HeatCell, HeatmapData
from uarm_tui.numbers import value as number
from uarm_tui.ui.widgets.lines import Line, LinesWidget, wrap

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
class _Box:
    y: int
    x0: int
    x1: int
    key: int



def show_line(target: Static, text: str) -> None:
    """Put one line (the cursor's) in ``target``, a layout pass only when its height may
    change: a whole-screen layout per heatmap redraw costs the worker much of its CPU
    at full speed, and a text no wider than the widget before and after is one line both times."""
    width = target.content_size.width
    before = target.content
    fits = width > 0 and isinstance(before, str) and "\n" not in text + before and max(cell_len(text), cell_len(before)) <= width
    target.update(text, layout=not fits)


class Heatmap(LinesWidget, can_focus=True):
    """Shows one :class:`HeatmapData`; ``cursor`` is the key of the cell under the cursor."""

    BINDINGS = [
        Binding("left,shift+left", "move_cursor(-1, 0)", "cursor left", show=False),
        Binding("right,shift+right", "move_cursor(1, 0)", "cursor right", show=False),
        Binding("up,shift+up", "move_cursor(0, -1)", "cursor up", show=False),
        Binding("down,shift+down", "move_cursor(0, 1)", "cursor down", show=False),
    ]

    class CursorMoved(Message):
        def __init__(self, heatmap: "Heatmap", cell: HeatCell | None) -> None:
            super().__init__()
            self.heatmap = heatmap
            self.cell = cell

    def __init__(self, data: HeatmapData | None = None, titled: bool = True, **kwargs) -> None:
        """``titled``: the data's title is the first line (False: the screen shows it in the panel's border)."""
        super().__init__(**kwargs)
        self.data = data
        self.titled = titled
        self.cursor: int | None = None
        self._boxes: list[_Box] = []

    # --- data --------------------------------------------------------------------
    def show(self, data: HeatmapData) -> None:
        """Draw ``data``; the cursor stays on its cell while the view stays the same."""
        if self.data is None or self.data.view != data.view or not any(c.key == self.cursor for c in data.cells()):
            cells = data.cells()
            self.cursor = data.best if data.best is not None else (cells[0].key if cells else None)
        self.data = data
        self._version += 1
        self.refresh()  # its size is the panel's (1fr), never its data's: no layout pass

    def cursor_cell(self) -> HeatCell | None:
        if self.data is None or self.cursor is None:
            return None
        try:
            return self.data.cell(self.cursor)
        except KeyError:
            return None

    def cursor_text(self) -> str:
        """``cursor: move (-0.30, -0.10, 0.02)  Q = -1.254  (greedy)``: the value to at
        most three decimals, as the dashboard's other values (the cells are rounded to fit)."""
        c = self.cursor_cell()
        if c is None or self.data is None:
            return "cursor: -"
        what = "max Q" if self.data.view == POSITIONS else "Q"
        value = "not visited" if c.value is None else f"{what} = {number(round(c.value, 3))}"
        marks = [m for m, on in (("greedy", c.key == self.data.best), ("taken", c.key == self.data.chosen)) if on]
        return f"cursor: {c.label}  {value}" + (f"  ({', '.join(marks)})" if marks else "")

    # --- layout --------------------------------------------------------------------
    def build(self, width: int, height: int) -> list[Line]:
        if self.data is None:
            self._boxes = []
            return [Line("(no data)")]
        lines, self._boxes = layout(self.data, width, self.cursor, height, self.titled)
        return lines

    # --- cursor --------------------------------------------------------------------
    def _box(self, key: int | None) -> _Box | None:
        return next((b for b in self._boxes if b.key == key), None)

    def action_move_cursor(self, dx: int, dy: int) -> None:
        self.current_lines()  # the boxes of the current layout
        here = self._box(self.cursor)
        if here is None:
            return
        cx, cy = (here.x0 + here.x1) / 2, here.y
        # stay in the row: on the compass across from -x is +x, not +y above it
        row_weight = 20 if self.data is not None and self.data.shape == COMPASS else 4
        best, best_d = None, None
        for b in self._boxes:
            bx = (b.x0 + b.x1) / 2
            ox, oy = bx - cx, b.y - cy
            ahead = ox * dx > 0 if dx else oy * dy > 0
            if not ahead:
                continue
            d = (abs(ox) + row_weight * abs(oy)) if dx else (abs(oy) + abs(ox) / 2)  # prefer staying in the row / column
            if best_d is None or d < best_d:
                best, best_d = b, d
        if best is not None:
            self.set_cursor(best.key)
        elif dy and self.data is not None and len(self._boxes) < len(self.data.cells()):  # some levels hidden
            self._next_level(dy)

    def _next_level(self, dy: int) -> None:
        """Past the last row shown: the same cell one level down (or up), which a
        drawing showing only some levels then brings into view."""
        panels = self.data.panels if self.data is not None else ()
        for i, p in enumerate(panels):
            for r, row in enumerate(p.rows):
                for c, cell in enumerate(row):
                    if cell.key == self.cursor and 0 <= i + dy < len(panels):
                        rows = panels[i + dy].rows
                        target = rows[min(r, len(rows) - 1)]
                        self.set_cursor(target[min(c, len(target) - 1)].key)
                        return

    def set_cursor(self, key: int) -> None:
        self.cursor = key
        self.redraw()
        self.current_lines()
        box = self._box(key)
        if box is not None and self.parent is not None and hasattr(self.parent, "scroll_to_region"):
            region = Region(box.x0, box.y, box.x1 - box.x0, 1).translate(self.virtual_region.offset)
            self.parent.scroll_to_region(region, animate=False)
        self.post_message(self.CursorMoved(self, self.cursor_cell()))

    def on_mouse_move(self, event) -> None:
        off = event.get_content_offset(self)
        if off is None:
            return
        for b in self._boxes:
            if b.y == off.y and b.x0 <= off.x < b.x1:
                if b.key != self.cursor:
                    self.cursor = b.key
                    self.redraw()
                    self.post_message(self.CursorMoved(self, self.cursor_cell()))
                return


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


def _header(data: HeatmapData, width: int, titled: bool) -> list[Line]:
    lines: list[Line] = wrap([(data.title, "bold")], width) if titled else []
    if data.note:
        lines += wrap([(data.note, "grey62")], width)
    return lines


def layout(data: HeatmapData, width: int, cursor: int | None, height: int | None = None, titled: bool = True) -> tuple[list[Line], list[_Box]]:
    """The heatmap's lines and where each cell landed (for the cursor and the mouse).

    The most readable form that fits ``width`` x ``height``: numbers in cells as
    wide as fit (level names above, then beside their rows to save lines), then
    coloured cells with only the marks (the cursor line gives the value); where
    even that is too tall, the levels around the cursor's with a line saying
    which levels show and how to reach the others. ``titled``: the title is the
    first line (else the panel's border shows it)."""
    if data.shape == COMPASS:
        return compass_layout(data, width, cursor, titled)
    header = _header(data, width, titled)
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
) -> tuple[list[Line], list[_Box]]:
    rng = data.value_range()
    lo, hi = rng if rng else (0.0, 0.0)
    cw = form.cw
    lines = list(header)
    boxes: list[_Box] = []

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
                    boxes.append(_Box(len(lines), x, x + cw, c.key))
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
            boxes.append(_Box(len(lines), x, x + len(body), c.key))
            line.append(body, style)
            line.append("   ")
            x += len(body) + 3
        lines.append(line)
    unseen = any(c.value is None for c in data.cells())
    lines.append(scale_line(lo, hi, cw, rng is not None, unseen, width))
    return lines, boxes


# --- the compass (relative moves) ---------------------------------------------------
# label before each cell, by the move's RELATIVE_MOVES name
COMPASS_LABELS = {"+y": "+y ↑ ", "-y": "-y ↓ ", "-x": "-x ← ", "up": "up   ", "down": "down ", "engage": "engage    ", "disengage": "disengage "}
BLOCKED_STYLE = "grey50"


def _short(c: HeatCell) -> str:
    """``+x`` from ``move +x`` (and ``move +x (blocked here)``); ``engage`` stays."""
    name = c.label.split(" (")[0]
    return name[5:] if name.startswith("move ") else name


class _Block:
    """A rectangle of lines (a title and rows of runs) with its cells' boxes, placed later."""

    def __init__(self, title: str) -> None:
        self.rows: list[list[tuple[str, str, int | None]]] = [[(title, "bold", None)]]  # (text, style, key of a cell)

    def row(self) -> list[tuple[str, str, int | None]]:
        self.rows.append([])
        return self.rows[-1]

    @property
    def width(self) -> int:
        return max(sum(len(t) for t, _, _ in r) for r in self.rows)


def compass_layout(data: HeatmapData, width: int, cursor: int | None, titled: bool = True) -> tuple[list[Line], list[_Box]]:
    """The eight values of a relative-move state: the x/y moves around a centre dot
    (+y above, -y below, -x left, +x right, as seen from above), up and down, the
    grip actions; the blocks side by side where they fit, else one under another."""
    rng = data.value_range()
    lo, hi = rng if rng else (0.0, 0.0)
    cw = 7 if width >= 41 else 6  # mark + value
    blocked = set(data.blocked)

    def cell(c: HeatCell) -> tuple[str, str, int]:
        mark = "*" if c.key == data.best else (">" if c.key == data.chosen else " ")
        style = colour(c.value, lo, hi) if c.value is not None else UNSEEN
        body = mark + (fmt(c.value, cw - 1) if c.value is not None else "·".rjust(cw - 1))
        return body, style + (" bold reverse" if c.key == cursor else ""), c.key

    def label(c: HeatCell, text: str) -> tuple[str, str, None]:
        return text, BLOCKED_STYLE if c.key in blocked else "", None

    xy, z = data.panels[0], data.panels[1]
    (top,), (left, right), (bottom,) = xy.rows
    a = _Block(xy.title)
    side = len(COMPASS_LABELS["-x"])
    centre = side + cw + 1  # the centre dot's column
    pad = " " * (centre - cw // 2 - side)
    for c in (top,):
        a.row().extend([(pad, "", None), label(c, COMPASS_LABELS[_short(c)]), cell(c)])
    a.row().extend([label(left, COMPASS_LABELS["-x"]), cell(left), (" · ", "bold", None), cell(right), label(right, " → +x")])
    a.row().extend([(pad, "", None), label(bottom, COMPASS_LABELS[_short(bottom)]), cell(bottom)])
    b = _Block(z.title)
    (up,), (down,) = z.rows
    b.row().extend([label(up, COMPASS_LABELS["up"]), cell(up)])
    b.row()
    b.row().extend([label(down, COMPASS_LABELS["down"]), cell(down)])
    c_ = _Block("grip")
    for g in data.extras:
        c_.row().extend([label(g, COMPASS_LABELS.get(_short(g), _short(g) + " ")), cell(g)])

    lines = _header(data, width, titled)
    boxes: list[_Box] = []
    groups: list[list[_Block]] = [[]]
    used = 0
    for blk in (a, b, c_):
        if groups[-1] and used + GAP + blk.width > width:
            groups.append([])
            used = 0
        used += (GAP if groups[-1] else 0) + blk.width
        groups[-1].append(blk)
    for group in groups:
        for r in range(max(len(blk.rows) for blk in group)):
            line = Line()
            x = 0
            for i, blk in enumerate(group):
                start = x
                for text, style, key in blk.rows[r] if r < len(blk.rows) else ():
                    if key is not None:
                        boxes.append(_Box(len(lines), x, x + len(text), key))
                    line.append(text, style)
                    x += len(text)
                if i < len(group) - 1:
                    fill = start + blk.width + GAP - x
                    line.append(" " * fill)
                    x += fill
            lines.append(line)
    if blocked:
        lines += wrap([("grey label: that move is blocked here (the gripper stays put)", BLOCKED_STYLE)], width)
    unseen = any(c.value is None for c in data.cells())
    lines.append(scale_line(lo, hi, cw, rng is not None, unseen, width))
    return lines, boxes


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
