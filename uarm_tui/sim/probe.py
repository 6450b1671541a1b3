"""Swept queries in a never-stepped space: does a straight move touch anything, and where first.

No contact, no physics (docs/simulator.md, "Exact and fast")."""

from __future__ import annotations

import math

from uarm_tui.sim.bodies import ALL_BITS, BIN, CAT, MM, OBJECT, Bodies, BodyPlan, cp, ffi
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.layouts import XY
from uarm_tui.sim.moves import H_EPS, SNAP, Point, Window, filter_cuts, height_windows

__all__ = ["Probe", "QUERY_SLACK"]

QUERY_SLACK = 1e-4  # mm added to a swept query's radius: Chipmunk sees contacts at 4e-7 mm of clearance


class Probe:
    """A Pymunk space that is only ever queried, never stepped: the standing object
    and the bin's walls (kinematic, placed), each shape in its filter category. A
    move is one straight segment at constant speed; between two heights at which a
    filter changes (a *stretch*) the fingers, and a held object, admit a fixed set
    of categories, so one ``segment_query_first`` with the disc's radius per disc
    and stretch finds the first contact along it (Chipmunk counts a segment that
    starts inside a shape as a hit at its start, so presses are found too)."""

    def __init__(self, scene: SceneConfig, plan: BodyPlan | None = None) -> None:
        self.scene = scene
        self._world = world = Bodies(plan or BodyPlan.of(scene), damping=False)
        self._space = world.space
        self.finger_r = world.plan.finger_r + QUERY_SLACK
        self.held_r = world.plan.object_r + QUERY_SLACK
        self.object = world.add_object(moving=False)
        self.bin = world.add_bin(moving=False, xy=None)
        self.at: tuple[XY | None, XY | None] = (None, None)
        self._hit = ffi.new("cpSegmentQueryInfo *")
        self._heights: dict[float | None, tuple[tuple[Window, Window, Window], tuple[float, ...]]] = {}

    def place(self, object_xy: XY | None, bin_xy: XY) -> None:
        if object_xy != self.at[0] and object_xy is not None:
            cp.cpBodySetPosition(self.object, (object_xy[0] * MM, object_xy[1] * MM))
            cp.cpSpaceReindexShapesForBody(self._space, self.object)
        if bin_xy != self.at[1]:
            cp.cpBodySetPosition(self.bin, (bin_xy[0] * MM, bin_xy[1] * MM))
            cp.cpSpaceReindexShapesForBody(self._space, self.bin)
        self.at = (object_xy, bin_xy)

    def _windows(self, hang: float | None) -> tuple[tuple[Window, Window, Window], tuple[float, ...]]:
        """The height windows for ``hang`` and the tip heights where a filter changes."""
        got = self._heights.get(hang)
        if got is None:
            windows = height_windows(self.scene, hang or 0.0)
            got = self._heights[hang] = (windows, filter_cuts(windows, hang))
        return got

    def first_contact(self, start: Point, target: Point, hang: float | None, standing: bool, surround: bool) -> float | None:
        """A lower bound on where along the move (as a fraction) the stepped
        detection would see its first contact; ``None``: it sees none. Each
        stretch is queried a little beyond its ends (``SNAP`` of travel, where a
        stepped move moves a height crossing), so it covers every sample that the
        stepping checks with that stretch's filters."""
        sx, sy, sz = start
        tx, ty, tz = target
        dz = tz - sz
        holding = hang is not None
        windows, heights = self._windows(hang)
        length = math.dist(start, target)
        pad = SNAP / length if length > 0.0 else 0.0
        first: float | None = None
        if holding and min(sz, tz) < hang - H_EPS:  # the held object would reach the floor where z = hang
            first = (hang - sz) / dz - pad
        bounds = [0.0, 1.0]
        if dz != 0.0:
            cuts = [f for f in ((c - sz) / dz for c in heights) if 0.0 < f < 1.0]
            if cuts:
                cuts.sort()
                bounds = [0.0, *cuts, 1.0]
        (b_lo, b_hi), (o_lo, o_hi), (h_lo, h_hi) = windows
        object_ok = standing and not surround
        query, space, hit = cp.cpSpaceSegmentQueryFirst, self._space, self._hit
        for i in range(len(bounds) - 1):
            f0, f1 = bounds[i], bounds[i + 1]
            if first is not None and f0 - pad >= first:
                break
            z = sz + dz * (f0 + f1) / 2
            finger = (CAT[BIN] if b_lo < z < b_hi else 0) | (CAT[OBJECT] if object_ok and o_lo < z < o_hi else 0)
            held = CAT[BIN] if holding and h_lo < z < h_hi else 0
            if not (finger or held):
                continue
            a, b = max(0.0, f0 - pad), min(1.0, f1 + pad)
            pa = ((sx + (tx - sx) * a) * MM, (sy + (ty - sy) * a) * MM)
            pb = ((sx + (tx - sx) * b) * MM, (sy + (ty - sy) * b) * MM)
            for bits, radius in ((finger, self.finger_r), (held, self.held_r)):
                if bits and query(space, pa, pb, radius, (0, ALL_BITS, bits), hit) != ffi.NULL:
                    f = a + (b - a) * hit.alpha
                    first = f if first is None else min(first, f)
        return first
