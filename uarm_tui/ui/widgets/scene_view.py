"""The scene, "2D plus height": a top-down view beside a side view, drawn to fit.

Painted by :mod:`uarm_tui.sim.render` (the same painter and glyphs as the
``ansi`` mode and ``replay --print``) at the largest scale that fits, so the
drawing scales with the panel, a displaced (shifted or turned) bin is drawn
where it really is, heights are to scale, and the gripper's path during a move
shows as a trail. The legend is always drawn, and the room the status lines may
need is kept whatever they say now, so the drawing does not jump when a line
wraps.
"""

from __future__ import annotations

import dataclasses
import functools
import math

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import Lattice, ViewGrid, glyphs, paint_side, paint_top, span
from uarm_tui.sim.interface import Place
from uarm_tui.ui.models.frames import SceneFrame, layout_name, layout_text
from uarm_tui.numbers import value
from uarm_tui.ui.widgets.lines import Canvas, Line, LinesWidget, Phrase, wrap

STYLE = {  # by the painter's kinds of cell
    "point": "grey42",
    "wall": "bold dark_orange3",
    "wall_bad": "bold white on red3",
    "inside": "on grey19",
    "object": "bold yellow",
    "toppled": "bold white on red3",
    "off": "bold white on red3",
    "in_bin": "bold green",
    "trail": "cyan",
    "gripper": "bold black on cyan",
    "engaged": "bold black on magenta",
    "holding": "bold black on green",
    "finger": "bold cyan",
    "target": "bold magenta",
    "start": "yellow",
    "": "",
    "label": "grey62",
}
# (columns, rows) per lattice step; half a row per step (two levels a line) only for
# fine lattices that fit no whole-row scale
SCALES = ((8, 4), (6, 3), (4, 2), (3, 1), (2, 1), (2, 0.5), (1, 0.5))
MARGIN = 5  # axis labels such as "-.12 "
GAP = 2
LEGEND = glyphs.legend()
LAYOUT_LEGEND = glyphs.legend(start=True)
EPS = 1e-9


@dataclasses.dataclass(frozen=True)
class _Fit:
    cols: int  # characters per lattice step, across
    rows: float  # lines per lattice step, up (an int, or 0.5 for fine lattices)
    side_by_side: bool
    labels: bool  # the x axis labelled under the views
    titles_below: bool  # both titles in the free space under the (shorter) top view


def _fit(scene: SceneConfig, width: int, height: int, extra_rows: int) -> _Fit | None:
    """The largest drawing that leaves ``extra_rows`` lines for the status and legend."""
    nx, ny, nz = scene.counts()
    for cols, rows in SCALES:
        if not isinstance(rows, int) and ((ny - 1) % 2 or (nz - 1) % 2):
            continue  # half a row per step only where every line is a lattice level, both ends included
        w = (nx - 1) * cols + 1 + MARGIN
        h_top, h_side = span(ny, rows), span(nz, rows)
        if 2 * w + GAP <= width and w >= len(TOP_TITLE) + 1:  # the two titles side by side do not run together
            for labels in (True, False):
                if max(h_top, h_side) + 1 + labels + extra_rows <= height:
                    return _Fit(cols, rows, True, labels, False)
            if h_top + 2 <= h_side and w >= len(SIDE_TITLE) and h_side + extra_rows <= height:
                return _Fit(cols, rows, True, False, True)
        if w <= width and h_top + h_side + 3 + extra_rows <= height:
            return _Fit(cols, rows, False, True, False)
    return None


TOP_TITLE, SIDE_TITLE = "top view (x→ y↑)", "side view (x→ z↑)"


def legend_lines(frame: SceneFrame, width: int, target: bool | None = None) -> list[Line]:
    """The legend, wrapped: the start mark with random layouts, the target in play mode."""
    shown = frame.target is not None if target is None else target
    items = glyphs.legend_items(start=frame.layout is not None, target=shown)
    return wrap([(item, STYLE["label"]) for item in items], width)


def draw_scene(scene: SceneConfig, frame: SceneFrame, width: int, height: int) -> list[Line]:
    """Lines of text, at most ``width`` x ``height``: views, status lines, legend.

    The status (gripper, object and bin, caption) is wrapped to the width and
    never cut: the drawing shrinks to leave room for it (down to putting the
    views' titles under the top view), and only when even the smallest drawing
    leaves no room are the legend, then the last status lines dropped. The room
    kept is the most the status can take at this width (a toppled object, a
    displaced bin, the longest step caption), so the drawing keeps its place."""
    status = [line for group in status_lines(scene, frame, width) for line in wrap(group, width)]
    legend = legend_lines(frame, width)
    kept = max(len(status), worst_status_rows(scene, frame, width))
    room = max(len(legend), len(legend_lines(frame, width, target=True)))
    fit = None
    pad = 0  # blank lines keeping the legend's place below a status shorter than it can be
    for rows_below, n_status, n_legend, pad in (
        [(kept + room, len(status), len(legend), kept - len(status)), (len(status) + len(legend), len(status), len(legend), 0)]
        + [(k, k, 0, 0) for k in range(len(status), 0, -1)]
    ):
        fit = _fit(scene, width, height, rows_below)
        if fit is not None:
            status, legend = status[:n_status], legend[:n_legend]
            break
    if fit is None:  # too small for any drawing: words only
        return status[: max(height, 1)]
    return (_views(scene, frame, fit, width) + status + [Line()] * pad + legend)[:height]


def _views(scene: SceneConfig, frame: SceneFrame, fit: _Fit, width: int) -> list[Line]:
    s = frame.snapshot
    displaced = _bin_displaced(scene, frame)
    top = paint_top(scene, s, fit.cols, fit.rows, frame.trail, frame.target, _start(frame), displaced)
    side = paint_side(scene, s, fit.cols, fit.rows, frame.trail, frame.target, displaced)
    w_view, h_top, h_side = top.grid.width, top.grid.height, side.grid.height
    first = 0 if fit.titles_below else 1  # the row the views start at
    labels = fit.labels
    if fit.side_by_side:
        canvas = Canvas(min(width, 2 * (w_view + MARGIN) + GAP), max(h_top, h_side) + first + labels)
        places = ((top, MARGIN, first), (side, 2 * MARGIN + w_view + GAP, first))
    else:
        canvas = Canvas(min(width, w_view + MARGIN), h_top + h_side + 3)
        places = ((top, MARGIN, first), (side, MARGIN, h_top + 2))
    if fit.titles_below:
        canvas.text(0, h_top, TOP_TITLE, STYLE["label"])
        canvas.text(0, h_top + 1, SIDE_TITLE, STYLE["label"])
    else:
        for (painting, left, top_row), title in zip(places, (TOP_TITLE, SIDE_TITLE)):
            canvas.text(left - MARGIN, top_row - 1, title, STYLE["label"])
    for painting, left, top_row in places:
        _place(canvas, painting, left, top_row)
    if labels:
        bottom = canvas.height - 1
        for painting, left, _ in places if fit.side_by_side else places[1:]:
            g = painting.grid
            canvas.text(left, bottom, _axis(g.lo_h), STYLE["label"])
            canvas.text(left + g.width - 4, bottom, _axis(g.hi_h), STYLE["label"])
    return canvas.lines()


def _place(canvas: Canvas, painting, left: int, top: int) -> None:
    """A painted view at (left, top), its levels labelled on the left."""
    g: ViewGrid = painting.grid
    for r, row in enumerate(painting.cells):
        for c, (ch, kind) in enumerate(row):
            if ch != " " or kind:
                canvas.put(left + c, top + r, ch, STYLE[kind])
    for r in g.level_rows():
        canvas.text(left - MARGIN, top + r, _axis(g.world(0, r)[1]), STYLE["label"])


def _axis(v: float) -> str:
    """A 4-character axis label: ``-.32``, ``+.14``."""
    return f"{v:+.2f}".replace("0.", ".")


def _start(frame: SceneFrame) -> tuple[float, float] | None:
    """Where this episode's object started (random layouts)."""
    if frame.layout is None:
        return None
    ox, oy = frame.layout["object"]
    return float(ox), float(oy)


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


@functools.lru_cache(maxsize=8)
def _longest_caption(scene: SceneConfig) -> str:
    """A step caption as long as this scene's can get (the longest action label and rule name)."""
    from uarm_tui.sim.interface import RULE_BY_NUMBER

    lat = Lattice(scene)
    label = max((lat.label(a) for a in range(lat.n_actions)), key=len)
    rule = max((f"{n} {r.name}" for n, r in RULE_BY_NUMBER.items()), key=len)
    n = scene.max_actions
    return f"step {n}/{n}: {label} · exploited · reward -10.25 (rule {rule})"


def worst_status_rows(scene: SceneConfig, frame: SceneFrame, width: int) -> int:
    """The most lines the status can take at ``width`` in this panel: a toppled,
    lifted object, a displaced bin, the frame's layout and the longest caption."""
    (x0, _), (y0, _), (_, z1) = scene.ranges()
    s = frame.snapshot
    worst = dataclasses.replace(
        s, gripper=(x0, y0, z1), engaged=True, holding=False, object=(x0, y0, 0.02), object_status=Place.TOPPLED,
        bin=(s.bin[0] + 0.0104, s.bin[1], -0.3),
    )
    probe = dataclasses.replace(frame, snapshot=worst, caption="")
    rows = sum(len(wrap(group, width)) for group in status_lines(scene, probe, width))
    if frame.caption:  # wrapped at its spaces, a line loses at most a word's length less one
        longest = max(frame.caption, _longest_caption(scene), key=len)
        word = max(len(w) for text in (frame.caption, longest) for w in text.split(" "))
        rows += math.ceil(len(longest) / max(width - word + 1, 1))
    return rows


# how the status names the object's place; a displaced bin is named on its own, the
# object (where it was left) then has no word of its own
OBJECT_WORDS = {
    Place.HELD: "held", Place.IN_BIN: "IN THE BIN", Place.TOPPLED: "TOPPLED", Place.OUTSIDE: "OUTSIDE",
    Place.STANDING: "standing", Place.BIN_DISPLACED: "",
}


NARROW = 50  # below this width the status uses its short forms


def bin_displaced_words(moved_mm: float, turned_deg: float) -> str:
    """``bin DISPLACED 9.4 mm +17°``; a turn that rounds to none is ``0°`` (never
    ``-0°``), and a bin only touched says so (any contact displaces it, by the rules)."""
    turned = round(turned_deg)
    angle = f"{turned:+d}°" if turned else "0°"
    if round(moved_mm) == 0 and turned == 0:
        return f"bin DISPLACED (touched: {value(round(moved_mm, 1))} mm, {angle})"
    return f"bin DISPLACED {value(round(moved_mm, 1))} mm {angle}"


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
        bin_words = bin_displaced_words(moved, math.degrees(s.bin[2]))
    else:
        bin_words = "bin in place"
    groups: list[list[Phrase]] = [gripper]
    unremarkable = s.holding or s.object_status in (Place.STANDING, Place.HELD)
    if not (narrow and not displaced and unremarkable):
        groups.append([(text, "") for text in (obj, bin_words) if text])
    uniform = scene.layout.uniform
    if frame.layout is not None and narrow:  # the drawing places both; the number says which layout
        groups[0].append((layout_name(frame.layout, uniform), ""))
    elif frame.layout is not None:
        groups.append([(layout_text(frame.layout, uniform), "")])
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
