"""Text drawings of a scene: a top-down view beside a side (height) view.

One painter for every drawing (the environment's ``ansi`` mode, ``replay
--print`` and the dashboard), so every view of the arm agrees: it samples the
scene's geometry at every character cell of a view, at any scale, and returns
glyphs (from :mod:`uarm_tui.sim.glyphs`) with the *kind* of thing each one
shows, which the dashboard colours. Heights are to scale: a row of the side
view stands for the height band from its level up to the next row's, so a
0.04 m object is 0.04 m of rows tall and a 0.08 m wall 0.08 m.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

from uarm_tui.sim import glyphs
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.lattice import Point

LEGEND = glyphs.legend()
EPS = 1e-9  # coordinates are sums of lattice steps: compare with a little slack
ANSI_COLS = 2  # characters per lattice step across in the plain drawing (a point, then what lies between)

Cell = tuple[str, str]  # (glyph, kind): kinds are "point", "wall", "wall_bad", "inside", "object", "in_bin",
# "toppled", "off", "trail", "target", "start", "finger", "gripper", "engaged", "holding", "" (empty)


@dataclasses.dataclass(frozen=True)
class SceneSnapshot:
    """What a drawing needs: positions in metres and the object's status."""

    gripper: Point
    engaged: bool
    holding: bool
    object: Point | None
    object_status: str
    bin: tuple[float, float, float]


def gripper_char(s: SceneSnapshot) -> str:
    return glyphs.GRIPPER_HOLDING if s.holding else (glyphs.GRIPPER_ENGAGED if s.engaged else glyphs.GRIPPER_OPEN)


def gripper_kind(s: SceneSnapshot) -> str:
    return "holding" if s.holding else ("engaged" if s.engaged else "gripper")


def half_up(v: float) -> int:
    return math.floor(v + 0.5)


def span(n: int, rows: float) -> int:
    """Lines that ``n`` lattice points take at ``rows`` lines per step."""
    return (n - 1) * rows + 1 if isinstance(rows, int) else half_up((n - 1) * rows) + 1


class ViewGrid:
    """Maps one view's coordinates (``h`` across, ``v`` up) to its cells."""

    def __init__(self, lo_h: float, hi_h: float, lo_v: float, hi_v: float, step: float, cols: int, rows: float) -> None:
        self.lo_h, self.hi_h, self.lo_v, self.hi_v, self.step = lo_h, hi_h, lo_v, hi_v, step
        self.cols, self.rows = cols, rows
        self.width = round((hi_h - lo_h) / step) * cols + 1
        self.height = span(round((hi_v - lo_v) / step) + 1, rows)

    def col(self, h: float) -> int:
        return round((h - self.lo_h) / self.step * self.cols)

    def row(self, v: float) -> int:
        if isinstance(self.rows, int):
            return round((self.hi_v - v) / self.step * self.rows)
        return half_up(round((self.hi_v - v) / self.step, 6) * self.rows)

    def world(self, c: int, r: int) -> tuple[float, float]:
        return self.lo_h + c * self.step / self.cols, self.hi_v - r * self.step / self.rows

    def on_point(self, c: int, r: int) -> bool:
        return c % self.cols == 0 and abs(r / self.rows - round(r / self.rows)) < 1e-6

    def level_rows(self) -> list[int]:
        """The rows that are lattice levels (every row, or every other at half a row a step)."""
        return [r for r in range(self.height) if self.on_point(0, r)]


class Painting:
    """A view's cells, painted back to front."""

    def __init__(self, grid: ViewGrid) -> None:
        self.grid = grid
        self.cells: list[list[Cell]] = [[(" ", "")] * grid.width for _ in range(grid.height)]

    def put(self, c: int, r: int, ch: str, kind: str) -> None:
        if 0 <= r < self.grid.height and 0 <= c < self.grid.width:
            self.cells[r][c] = (ch, kind)

    def put_clamped(self, c: int, r: int, ch: str, kind: str) -> None:
        """Inside the view, or an arrow at its edge pointing where it went (never over the labels)."""
        g = self.grid
        side = "left" if c < 0 else "right" if c >= g.width else "up" if r < 0 else "down" if r >= g.height else None
        if side is not None:
            ch, kind = glyphs.OFF_VIEW[side], "off"
        self.put(min(max(c, 0), g.width - 1), min(max(r, 0), g.height - 1), ch, kind)

    def text(self) -> list[str]:
        return ["".join(ch for ch, _ in row) for row in self.cells]


def _bin_local(pose: tuple[float, float, float], x: float, y: float) -> tuple[float, float]:
    bx, by, angle = pose
    c, s = math.cos(angle), math.sin(angle)
    return (x - bx) * c + (y - by) * s, -(x - bx) * s + (y - by) * c


def _object_kind(s: SceneSnapshot) -> str:
    return {"in_bin": "in_bin", "toppled": "toppled"}.get(s.object_status, "object")


def top_grid(scene: SceneConfig, cols: int, rows: float) -> ViewGrid:
    (x0, x1), (y0, y1), _ = scene.ranges()
    return ViewGrid(x0, x1, y0, y1, scene.step, cols, rows)


def side_grid(scene: SceneConfig, cols: int, rows: float) -> ViewGrid:
    (x0, x1), _, (z0, z1) = scene.ranges()
    return ViewGrid(x0, x1, z0, z1, scene.step, cols, rows)


def paint_top(
    scene: SceneConfig, s: SceneSnapshot, cols: int, rows: float, trail: Sequence[Point] = (),
    target: Point | None = None, start: tuple[float, float] | None = None, displaced: bool = False,
) -> Painting:
    """The top view (x right, y up). A cell is wall where the bin's wall covers part
    of it: it overlaps the bin's outline and does not lie wholly inside the opening
    (a cell that only touches the opening's edge is inside, so a coarse drawing keeps
    the bin open)."""
    g = top_grid(scene, cols, rows)
    p = Painting(g)
    b = scene.bin
    dx, dy = scene.step / g.cols / 2, scene.step / g.rows / 2
    wall = "wall_bad" if displaced else "wall"
    for r in range(g.height):
        for c in range(g.width):
            x, y = g.world(c, r)
            u, v = _bin_local(s.bin, x, y)
            outer = abs(u) < b.half_width + dx - EPS and abs(v) < b.half_depth + dy - EPS
            inner = abs(u) + dx <= b.half_width - b.wall + EPS and abs(v) + dy <= b.half_depth - b.wall + EPS
            point = g.on_point(c, r)
            if outer and not inner:
                p.put(c, r, glyphs.WALL, wall)
            elif outer:
                p.put(c, r, glyphs.POINT if point else " ", "inside")
            elif point:
                p.put(c, r, glyphs.POINT, "point")
    for q in trail:
        p.put(g.col(q[0]), g.row(q[1]), glyphs.PATH, "trail")
    if target is not None:
        p.put(g.col(target[0]), g.row(target[1]), glyphs.TARGET, "target")
    if start is not None:
        p.put(g.col(start[0]), g.row(start[1]), glyphs.START, "start")
    if s.object is not None and not s.holding:
        ch = glyphs.TOPPLED if s.object_status == "toppled" else glyphs.OBJECT
        p.put_clamped(g.col(s.object[0]), g.row(s.object[1]), ch, _object_kind(s))
    p.put(g.col(s.gripper[0]), g.row(s.gripper[1]), gripper_char(s), gripper_kind(s))
    return p


def paint_side(
    scene: SceneConfig, s: SceneSnapshot, cols: int, rows: float, trail: Sequence[Point] = (),
    target: Point | None = None, displaced: bool = False,
) -> Painting:
    """The side view (x right, z up): walls and object to scale (a row is the band
    from its height up to the next row's)."""
    g = side_grid(scene, cols, rows)
    p = Painting(g)
    b, o = scene.bin, scene.object
    dx = scene.step / g.cols / 2
    wall = "wall_bad" if displaced else "wall"
    bx = s.bin[0]
    left_wall, right_wall = bx - b.half_width + b.wall / 2, bx + b.half_width - b.wall / 2
    for r in range(g.height):
        for c in range(g.width):
            x, z = g.world(c, r)
            in_wall = abs(x - left_wall) <= b.wall / 2 + dx or abs(x - right_wall) <= b.wall / 2 + dx
            if in_wall and z < b.height - EPS:
                p.put(c, r, glyphs.WALL, wall)
            elif g.on_point(c, r):
                p.put(c, r, glyphs.POINT, "point")
    for q in trail:
        p.put(g.col(q[0]), g.row(q[2]), glyphs.PATH, "trail")
    if target is not None:
        p.put(g.col(target[0]), g.row(target[2]), glyphs.TARGET, "target")
    if s.object is not None:
        ox, _, oz = s.object
        if s.object_status == "toppled":
            lo, hi = g.col(ox - o.height / 2), g.col(ox + o.height / 2)
            for c in range(max(lo, 0), min(hi, g.width - 1) + 1):
                p.put(c, g.row(max(oz, g.lo_v)), glyphs.TOPPLED, "toppled")
            if lo > g.width - 1 or hi < 0:
                p.put_clamped(lo if hi < 0 else hi, g.row(max(oz, g.lo_v)), glyphs.TOPPLED, "toppled")
        else:
            kind = _object_kind(s)
            c = g.col(ox)
            filled = [r for r in range(g.height) if oz - EPS <= g.world(0, r)[1] < oz + o.height - EPS]
            for r in filled or [g.row(oz)]:
                p.put_clamped(c, r, glyphs.OBJECT, kind)
    gx, _, gz = s.gripper
    for r in range(max(g.row(gz + scene.gripper.height), 0), g.row(gz)):
        p.put(g.col(gx), r, glyphs.FINGER, "finger")
    p.put(g.col(gx), g.row(gz), gripper_char(s), gripper_kind(s))
    return p


def draw(scene: SceneConfig, s: SceneSnapshot) -> list[str]:
    """The top view (x right, y up) and the side view (x right, z up), side by side,
    in plain text: a lattice point every other character, walls where they are."""
    top = paint_top(scene, s, ANSI_COLS, 1)
    side = paint_side(scene, s, ANSI_COLS, 1)
    tg, sg = top.grid, side.grid
    top_rows = [f"y{tg.world(0, r)[1]:+.2f} " + line for r, line in enumerate(top.text())]
    side_rows = [f"z{sg.world(0, r)[1]:.2f} " + line for r, line in enumerate(side.text())]
    width = max(len(r) for r in top_rows)
    lines = ["top view (x ->, y ^)".ljust(width) + "   side view (x ->, z ^)"]
    for i in range(max(len(top_rows), len(side_rows))):
        left = top_rows[i] if i < len(top_rows) else ""
        right = side_rows[i] if i < len(side_rows) else ""
        lines.append(left.ljust(width) + "   " + right)
    lines.append(" " * 7 + f"x from {tg.lo_h:+.2f} to {tg.hi_h:+.2f}")
    lines.append(LEGEND)
    return lines
