"""The learned values' heatmap (a table's or a network's): panels of coloured cells with
their numbers, a colour scale, markers for the greedy choice, and a cursor that shows a
cell's exact value.

Draws a :class:`~uarm_tui.ui.models.heatmap_model.HeatmapData` in the space it
has, never scrolled: wider cells and more panels per row when there is room,
level names beside their rows or coloured cells without numbers when there is
not, and as a last resort the levels around the cursor with a line naming the
rest (heat_grid.py; relative moves: heat_compass.py; cells and scale: heat_style.py). Markers:
``*`` greedy action / best position, ``>`` action taken (replays), ``@`` the
gripper's own cell (position view). Arrow keys (or shift+arrows, for screens
where plain arrows step) and the mouse move the cursor.
"""

from __future__ import annotations

from rich.cells import cell_len
from textual.binding import Binding
from textual.geometry import Region
from textual.message import Message
from textual.widgets import Static

from uarm_tui.numbers import value as number
from uarm_tui.ui.models.heatmap_model import COMPASS, POSITIONS, HeatCell, HeatmapData
from uarm_tui.ui.widgets.heat_grid import layout
from uarm_tui.ui.widgets.heat_style import CellBox, fmt
from uarm_tui.ui.widgets.lines import Line, LinesWidget

__all__ = ["Heatmap", "show_line", "layout", "fmt"]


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
        self._boxes: list[CellBox] = []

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
    def _box(self, key: int | None) -> CellBox | None:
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
