"""The Q-table heatmap: panels of coloured cells with their numbers, a colour
scale, markers for the greedy choice, and a cursor that shows a cell's exact value.

Draws a :class:`~uarm_tui.ui.models.heatmap_model.HeatmapData`; the layout adapts to
the width (wider cells and more panels per row when there is room). Markers:
``*`` greedy action / best position, ``>`` action taken (replays), ``@`` the
gripper's own cell (position view). Arrow keys (or shift+arrows, for screens
where plain arrows step) and the mouse move the cursor.
"""

from __future__ import annotations

import dataclasses

from textual.binding import Binding
from textual.geometry import Region, Size
from textual.message import Message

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

    def __init__(self, data: HeatmapData | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        self.data = data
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
        self.refresh(layout=True)

    def cursor_cell(self) -> HeatCell | None:
        if self.data is None or self.cursor is None:
            return None
        try:
            return self.data.cell(self.cursor)
        except KeyError:
            return None

    def cursor_text(self) -> str:
        """``cursor: move (-0.30, -0.10, 0.02)  Q = -1.25  (greedy)``: the value to six
        significant digits (the cells are rounded to fit)."""
        c = self.cursor_cell()
        if c is None or self.data is None:
            return "cursor: -"
        what = "max Q" if self.data.view == POSITIONS else "Q"
        value = "not visited" if c.value is None else f"{what} = {number(c.value)}"
        marks = [m for m, on in (("greedy", c.key == self.data.best), ("taken", c.key == self.data.chosen)) if on]
        return f"cursor: {c.label}  {value}" + (f"  ({', '.join(marks)})" if marks else "")

    # --- layout --------------------------------------------------------------------
    def build(self, width: int, height: int) -> list[Line]:
        if self.data is None:
            self._boxes = []
            return [Line("(no data)")]
        lines, self._boxes = layout(self.data, width, self.cursor)
        return lines

    def get_content_height(self, container: Size, viewport: Size, width: int) -> int:
        if self.data is None:
            return 1
        return len(layout(self.data, width, self.cursor)[0])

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


def layout(data: HeatmapData, width: int, cursor: int | None) -> tuple[list[Line], list[_Box]]:
    """The heatmap's lines and where each cell landed (for the cursor and the mouse)."""
    if data.shape == COMPASS:
        return compass_layout(data, width, cursor)
    rng = data.value_range()
    lo, hi = rng if rng else (0.0, 0.0)
    n_cols = max((len(p.rows[0]) for p in data.panels if p.rows), default=1)
    fits = {w: (width + GAP) // (n_cols * w + GAP) for w in CELL_WIDTHS}
    target = max(1, min(len(data.panels), 3, max(fits.values())))
    cw = next((w for w in CELL_WIDTHS if fits[w] >= target), CELL_WIDTHS[-1])  # widest cells fitting as many panels
    per_row = max(1, min(fits[cw], len(data.panels)))
    lines: list[Line] = wrap([(data.title, "bold")], width)
    if data.note:
        lines += wrap([(data.note, "grey62")], width)
    boxes: list[_Box] = []

    def cell_text(c: HeatCell, w: int) -> tuple[str, str]:
        mark = "*" if c.key == data.best else (">" if c.key == data.chosen else ("@" if c.key == data.current else " "))
        if c.value is None:
            body, style = mark + "·".rjust(w - 1), UNSEEN
        else:
            body, style = mark + fmt(c.value, w - 1), colour(c.value, lo, hi)
        if c.key == cursor:
            style += " bold reverse"
        return body, style

    for start in range(0, len(data.panels), per_row):
        group = data.panels[start : start + per_row]
        title = Line()
        for i, p in enumerate(group):
            pw = len(p.rows[0]) * cw if p.rows else 0
            title.append((p.title[:pw]).ljust(pw) + (" " * GAP if i < len(group) - 1 else ""), "bold")
        lines.append(title)
        for r in range(max(len(p.rows) for p in group)):
            line = Line()
            x = 0
            for i, p in enumerate(group):
                for c in p.rows[r] if r < len(p.rows) else ():
                    body, style = cell_text(c, cw)
                    boxes.append(_Box(len(lines), x, x + cw, c.key))
                    line.append(body, style)
                    x += cw
                if i < len(group) - 1:
                    line.append(" " * GAP)
                    x += GAP
            lines.append(line)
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


def compass_layout(data: HeatmapData, width: int, cursor: int | None) -> tuple[list[Line], list[_Box]]:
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

    lines: list[Line] = wrap([(data.title, "bold")], width)
    if data.note:
        lines += wrap([(data.note, "grey62")], width)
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
