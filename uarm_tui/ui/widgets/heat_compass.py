"""The heatmap of a relative-move state: the eight values around a centre dot, as seen from above."""

from __future__ import annotations

from uarm_tui.ui.models.heatmap_model import HeatCell, HeatmapData
from uarm_tui.ui.widgets.heat_style import GAP, UNSEEN, CellBox, colour, fmt, header_lines, scale_line
from uarm_tui.ui.widgets.lines import Line, wrap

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


def compass_layout(data: HeatmapData, width: int, cursor: int | None, titled: bool = True) -> tuple[list[Line], list[CellBox]]:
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

    lines = header_lines(data, width, titled)
    boxes: list[CellBox] = []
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
                        boxes.append(CellBox(len(lines), x, x + len(text), key))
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
