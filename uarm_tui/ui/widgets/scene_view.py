"""The scene, "2D plus height": a top-down view beside a side view, drawn to fit.

Drawn from a :class:`~uarm_tui.ui.models.frames.SceneFrame` by sampling the scene's
geometry at every character cell, so the drawing scales with the panel, a
displaced (shifted or turned) bin is drawn where it really is, and the
gripper's path during a move shows as a trail. Letters follow
:mod:`uarm_tui.sim.render` (G open, E engaged and empty, H holding).
"""

from __future__ import annotations

import dataclasses
import math

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.interface import Place
from uarm_tui.sim.render import SceneSnapshot, gripper_char
from uarm_tui.ui.models.frames import SceneFrame, layout_text
from uarm_tui.numbers import value
from uarm_tui.ui.widgets.lines import Canvas, Line, LinesWidget, Phrase, wrap

STYLE = {
    "grid": "grey42",
    "wall": "bold dark_orange3",
    "wall_bad": "bold white on red3",
    "inside": "on grey19",
    "object": "bold yellow",
    "toppled": "bold white on red3",
    "in_bin": "bold green",
    "trail": "cyan",
    "gripper": "bold black on cyan",
    "engaged": "bold black on magenta",
    "holding": "bold black on green",
    "finger": "bold cyan",
    "target": "bold magenta",
    "label": "grey62",
    "start": "yellow",
}
# (columns, rows) per lattice step; half a row per step (two levels a line) only for
# fine lattices that fit no whole-row scale
SCALES = ((8, 4), (6, 3), (4, 2), (3, 1), (2, 1), (2, 0.5), (1, 0.5))
MARGIN = 5  # axis labels such as "-.12 "
GAP = 2
LEGEND = "G open  E engaged  H holding  ● object  ✕ toppled  ▒ bin  · path"
LAYOUT_LEGEND = "G open  E engaged  H holding  ● object  ○ its start  ✕ toppled  ▒ bin"
EPS = 1e-9  # coordinates are sums of lattice steps: compare with a little slack


def _gripper_style(s: SceneSnapshot) -> str:
    return STYLE["holding"] if s.holding else (STYLE["engaged"] if s.engaged else STYLE["gripper"])


class _Grid:
    """Maps lattice coordinates to canvas cells for one view."""

    def __init__(self, lo_h: float, lo_v: float, hi_v: float, step: float, cols: int, rows: int, left: int, top: int) -> None:
        self.lo_h, self.lo_v, self.hi_v, self.step = lo_h, lo_v, hi_v, step
        self.cols, self.rows, self.left, self.top = cols, rows, left, top

    def col(self, h: float) -> int:
        return self.left + round((h - self.lo_h) / self.step * self.cols)

    def row(self, v: float) -> int:
        if isinstance(self.rows, int):
            return self.top + round((self.hi_v - v) / self.step * self.rows)
        return self.top + _half_up(round((self.hi_v - v) / self.step, 6) * self.rows)

    def world(self, c: int, r: int) -> tuple[float, float]:
        return (self.lo_h + (c - self.left) * self.step / self.cols, self.hi_v - (r - self.top) * self.step / self.rows)


@dataclasses.dataclass(frozen=True)
class _Fit:
    cols: int  # characters per lattice step, across
    rows: float  # lines per lattice step, up (an int, or 0.5 for fine lattices)
    side_by_side: bool
    labels: bool  # the x axis labelled under the views
    titles_below: bool  # both titles in the free space under the (shorter) top view


def _fit(scene: SceneConfig, width: int, height: int, extra_rows: int) -> _Fit | None:
    """The largest drawing that leaves ``extra_rows`` lines for the status."""
    nx, ny, nz = scene.counts()
    for cols, rows in SCALES:
        if not isinstance(rows, int) and ((ny - 1) % 2 or (nz - 1) % 2):
            continue  # half a row per step only where every line is a lattice level, both ends included
        w = (nx - 1) * cols + 1 + MARGIN
        h_top, h_side = _span(ny, rows), _span(nz, rows)
        if 2 * w + GAP <= width and w >= len(TOP_TITLE) + 1:  # the two titles side by side do not run together
            for labels in (True, False):
                if max(h_top, h_side) + 1 + labels + extra_rows <= height:
                    return _Fit(cols, rows, True, labels, False)
            if h_top + 2 <= h_side and w >= len(SIDE_TITLE) and h_side + extra_rows <= height:
                return _Fit(cols, rows, True, False, True)
        if w <= width and h_top + h_side + 3 + extra_rows <= height:
            return _Fit(cols, rows, False, True, False)
    return None


def _half_up(v: float) -> int:
    return math.floor(v + 0.5)


def _span(n: int, rows: float) -> int:
    """Lines that ``n`` lattice points take at ``rows`` lines per step."""
    return (n - 1) * rows + 1 if isinstance(rows, int) else _half_up((n - 1) * rows) + 1


TOP_TITLE, SIDE_TITLE = "top view (x→ y↑)", "side view (x→ z↑)"


def draw_scene(scene: SceneConfig, frame: SceneFrame, width: int, height: int) -> list[Line]:
    """Lines of text, at most ``width`` x ``height``: views, then status lines.

    The status (gripper, object and bin, caption) is wrapped to the width and
    never cut: the drawing shrinks to leave room for it (down to putting the
    views' titles under the top view), and only when even the smallest drawing
    leaves no room are the last status lines dropped."""
    status = [line for group in status_lines(scene, frame, width) for line in wrap(group, width)]
    fit = None
    for keep in range(len(status), 0, -1):
        fit = _fit(scene, width, height, keep)
        if fit is not None:
            status = status[:keep]
            break
    if fit is None:  # too small for any drawing: words only
        return status[: max(height, 1)]
    cols, rows, labels = fit.cols, fit.rows, fit.labels
    nx, ny, nz = scene.counts()
    (x0, x1), (y0, y1), (z0, z1) = scene.ranges()
    w_view = (nx - 1) * cols + 1
    h_top, h_side = _span(ny, rows), _span(nz, rows)
    first = 0 if fit.titles_below else 1  # the row the views start at
    top = _Grid(x0, y0, y1, scene.step, cols, rows, MARGIN, first)
    if fit.side_by_side:
        canvas = Canvas(min(width, 2 * (w_view + MARGIN) + GAP), max(h_top, h_side) + first + labels)
        side = _Grid(x0, z0, z1, scene.step, cols, rows, 2 * MARGIN + w_view + GAP, first)
    else:
        canvas = Canvas(min(width, w_view + MARGIN), h_top + h_side + 3)
        side = _Grid(x0, z0, z1, scene.step, cols, rows, MARGIN, h_top + 2)
    if fit.titles_below:
        canvas.text(0, h_top, TOP_TITLE, STYLE["label"])
        canvas.text(0, h_top + 1, SIDE_TITLE, STYLE["label"])
    else:
        canvas.text(top.left - MARGIN, top.top - 1, TOP_TITLE, STYLE["label"])
        canvas.text(side.left - MARGIN, side.top - 1, SIDE_TITLE, STYLE["label"])
    _draw_top(canvas, top, scene, frame, nx, ny)
    _draw_side(canvas, side, scene, frame, nx, nz)
    if labels:
        bottom = canvas.height - 1
        for g in (top, side) if fit.side_by_side else (side,):
            canvas.text(g.left, bottom, _axis(x0), STYLE["label"])
            canvas.text(g.col(x1) - 3, bottom, _axis(x1), STYLE["label"])
    lines = canvas.lines() + status
    legend = LEGEND if frame.layout is None else LAYOUT_LEGEND
    if len(lines) < height and len(legend) <= width:
        lines.append(Line(legend, STYLE["label"]))
    return lines[:height]


def _axis(v: float) -> str:
    """A 4-character axis label: ``-.32``, ``+.14``."""
    return f"{v:+.2f}".replace("0.", ".")


def _bin_local(scene: SceneConfig, pose: tuple[float, float, float], x: float, y: float) -> tuple[float, float]:
    bx, by, angle = pose
    c, s = math.cos(angle), math.sin(angle)
    return (x - bx) * c + (y - by) * s, -(x - bx) * s + (y - by) * c


def _bin_home(scene: SceneConfig, frame: SceneFrame) -> tuple[float, float]:
    """Where the bin stands at the start: the episode's layout's place, else the scene's."""
    if frame.layout is not None:
        bx, by = frame.layout["bin"]
        return float(bx), float(by)
    return scene.bin.x, scene.bin.y


def _bin_displaced(scene: SceneConfig, frame: SceneFrame) -> bool:
    pose = frame.snapshot.bin
    hx, hy = _bin_home(scene, frame)
    return math.hypot(pose[0] - hx, pose[1] - hy) > 1e-4 or abs(pose[2]) > 1e-3


def _draw_top(c: Canvas, g: _Grid, scene: SceneConfig, frame: SceneFrame, nx: int, ny: int) -> None:
    s = frame.snapshot
    b = scene.bin
    (x0, _), (y0, y1), _ = scene.ranges()
    dx, dy = scene.step / g.cols / 2, scene.step / g.rows / 2
    wall = STYLE["wall_bad"] if _bin_displaced(scene, frame) else STYLE["wall"]
    for r in range(g.row(y1), g.row(y0) + 1):
        for col in range(g.col(x0), g.left + (nx - 1) * g.cols + 1):
            x, y = g.world(col, r)
            u, v = _bin_local(scene, s.bin, x, y)
            # a cell is wall when the wall covers part of it: it overlaps the bin's outline
            # and does not lie wholly inside the opening (a cell that only touches the
            # opening's edge is inside, so a coarse drawing keeps the bin open)
            outer = abs(u) < b.half_width + dx - EPS and abs(v) < b.half_depth + dy - EPS
            inner = abs(u) + dx <= b.half_width - b.wall + EPS and abs(v) + dy <= b.half_depth - b.wall + EPS
            on_point = (col - g.left) % g.cols == 0 and (r - g.top) % g.rows == 0
            if outer and not inner:
                c.put(col, r, "▒", wall)
            elif outer:
                c.put(col, r, "·" if on_point else " ", STYLE["inside"])
            elif on_point:
                c.put(col, r, "·", STYLE["grid"])
        if (r - g.top) % g.rows == 0:
            c.text(g.left - MARGIN, r, _axis(g.world(g.left, r)[1]), STYLE["label"])
    for p in frame.trail:
        c.put(g.col(p[0]), g.row(p[1]), "•", STYLE["trail"])
    if frame.target is not None:
        c.put(g.col(frame.target[0]), g.row(frame.target[1]), "+", STYLE["target"])
    if frame.layout is not None:  # where this episode's object started
        ox, oy = frame.layout["object"]
        c.put(g.col(ox), g.row(oy), "○", STYLE["start"])
    if s.object is not None and not s.holding:
        ch, style = {Place.TOPPLED: ("✕", STYLE["toppled"]), Place.IN_BIN: ("●", STYLE["in_bin"])}.get(s.object_status, ("●", STYLE["object"]))
        c.put(g.col(s.object[0]), g.row(s.object[1]), ch, style)
    c.put(g.col(s.gripper[0]), g.row(s.gripper[1]), gripper_char(s), _gripper_style(s))


def _draw_side(c: Canvas, g: _Grid, scene: SceneConfig, frame: SceneFrame, nx: int, nz: int) -> None:
    s = frame.snapshot
    b, o = scene.bin, scene.object
    (x0, x1), _, (z0, z1) = scene.ranges()
    dx = scene.step / g.cols / 2
    wall = STYLE["wall_bad"] if _bin_displaced(scene, frame) else STYLE["wall"]
    bx = s.bin[0]
    for r in range(g.row(z1), g.row(z0) + 1):
        for col in range(g.col(x0), g.left + (nx - 1) * g.cols + 1):
            x, z = g.world(col, r)
            in_wall = (abs(x - (bx - b.half_width + b.wall / 2)) <= b.wall / 2 + dx or abs(x - (bx + b.half_width - b.wall / 2)) <= b.wall / 2 + dx)
            if in_wall and z < b.height - 1e-9:
                c.put(col, r, "▒", wall)
            elif (col - g.left) % g.cols == 0 and (r - g.top) % g.rows == 0:
                c.put(col, r, "·", STYLE["grid"])
        if (r - g.top) % g.rows == 0:
            c.text(g.left - MARGIN, r, _axis(g.world(g.left, r)[1]), STYLE["label"])
    for p in frame.trail:
        c.put(g.col(p[0]), g.row(p[2]), "•", STYLE["trail"])
    if frame.target is not None:
        c.put(g.col(frame.target[0]), g.row(frame.target[2]), "+", STYLE["target"])
    if s.object is not None:
        ox, _, oz = s.object
        if s.object_status == Place.TOPPLED:
            lo_col, hi_col = g.col(max(ox - o.height / 2, x0)), g.col(min(ox + o.height / 2, x1))  # not over the axis labels
            for col in range(lo_col, hi_col + 1):
                c.put(col, g.row(max(oz, z0)), "▬", STYLE["toppled"])
        else:
            style = STYLE["in_bin"] if s.object_status == Place.IN_BIN else STYLE["object"]
            for r in range(g.row(oz + o.height), g.row(oz) + 1):
                c.put(g.col(ox), r, "█", style)
    gx, _, gz = s.gripper
    for r in range(max(g.row(gz + scene.gripper.height), g.row(z1)), g.row(gz)):
        c.put(g.col(gx), r, "┃", STYLE["finger"])
    c.put(g.col(gx), g.row(gz), gripper_char(s), _gripper_style(s))


# how the status names the object's place; a displaced bin is named on its own, the
# object (where it was left) then has no word of its own
OBJECT_WORDS = {
    Place.HELD: "held", Place.IN_BIN: "IN THE BIN", Place.TOPPLED: "TOPPLED", Place.OUTSIDE: "OUTSIDE",
    Place.STANDING: "standing", Place.BIN_DISPLACED: "",
}


NARROW = 50  # below this width the status uses its short forms


def status_lines(scene: SceneConfig, frame: SceneFrame, width: int = 10**6) -> list[list[Phrase]]:
    """The words under the picture, in groups that each start a line (and wrap):
    gripper position, height and grip; object and bin; the caption.

    Narrow panels get short forms: the gripper's height as its third coordinate,
    the object without coordinates (the drawing places it), and no object line
    at all while nothing is notable (standing or held, bin in place)."""
    s = frame.snapshot
    narrow = width < NARROW
    grip = "holding" if s.holding else (("engaged" if narrow else "engaged, empty") if s.engaged else "open")
    x, y, z = s.gripper
    if narrow:
        gripper = [(f"gripper ({x:+.2f}, {y:+.2f}, {z:.2f})", ""), (grip, "")]
    else:
        gripper = [(f"gripper ({x:+.2f}, {y:+.2f})", ""), (f"height {z:.2f} m", ""), (grip, "")]
    displaced = _bin_displaced(scene, frame)
    where = OBJECT_WORDS[Place.HELD] if s.holding else OBJECT_WORDS.get(s.object_status, str(s.object_status))
    if s.object is None:
        obj = f"object {s.object_status}"
    elif narrow:
        obj = f"object {where}" if where else ""
    else:
        ox, oy, oz = s.object
        obj = " ".join(w for w in ("object", where) if w) + f" ({ox:+.3f}, {oy:+.3f}" + (f", {oz:.2f})" if oz > EPS else ")")
    if displaced:
        hx, hy = _bin_home(scene, frame)
        moved = math.hypot(s.bin[0] - hx, s.bin[1] - hy) * 1000
        bin_words = f"bin DISPLACED {value(round(moved, 1))} mm {math.degrees(s.bin[2]):+.0f}°"
    else:
        bin_words = "bin in place"
    groups: list[list[Phrase]] = [gripper]
    unremarkable = s.holding or s.object_status in (Place.STANDING, Place.HELD)
    if not (narrow and not displaced and unremarkable):
        groups.append([(text, "") for text in (obj, bin_words) if text])
    if frame.layout is not None and narrow:  # the drawing places both; the number says which layout
        groups[0].append((f"layout {frame.layout['index']}", ""))
    elif frame.layout is not None:
        groups.append([(layout_text(frame.layout), "")])
    if frame.caption:
        groups.append([(frame.caption, "")])
    return groups


class SceneView(LinesWidget):
    """Shows the latest frame; cheap to refresh (one canvas per frame)."""


    def __init__(self, scene: SceneConfig, frame: SceneFrame, **kwargs) -> None:
        super().__init__(**kwargs)
        self.scene = scene
        self.frame = frame

    def show(self, frame: SceneFrame) -> None:
        self.frame = frame
        self.redraw()

    def build(self, width: int, height: int) -> list[Line]:
        return draw_scene(self.scene, self.frame, width, height)
