"""Layouts: where the object and the bin stand at the start of an episode.

With ``[scene.layout]`` at its default (both ``"fixed"``) there is one layout, the
configured one. A ``"random"`` object may start on any interior lattice xy (the
gripper reaches it by a straight vertical descent) whose footprint is inside the
active space; a ``"random"`` bin may stand a whole number of lattice steps from its
configured centre, wholly inside the active space. A layout pairs the two when
the bin is clear of the object (room for the gripper between them, as
``check_geometry`` asks of the configured pair) and has at least one drop point
(a lattice xy the gripper reaches from which a released object lands in it).
``sim.witness`` further keeps only the layouts whose episode can succeed.

Pure geometry: no Pymunk, so the scene's validation can count layouts cheaply.
"""

from __future__ import annotations

import dataclasses
import math

from uarm_tui.sim.config import LayoutSpec, SceneConfig
from uarm_tui.sim.interface import TERMINAL_PLACES, XY, LayoutInfo

H_EPS = 1e-9  # m: lengths closer than this are equal


@dataclasses.dataclass(frozen=True)
class Layout:
    """One start layout: the object's and the bin's centres, and the bin's slot
    (its index in :attr:`LayoutSet.bins`, the part of the observation that says
    where the bin is)."""

    index: int
    object: XY
    bin: XY
    bin_slot: int

    def info(self) -> LayoutInfo:
        """``info["layout"]``: plain data."""
        return {"index": self.index, "object": self.object, "bin": self.bin}


@dataclasses.dataclass(frozen=True)
class LayoutSet:
    """Every bin position a layout uses (in slot order) and every layout (in index
    order: by object position, lattice xy order, then by bin slot)."""

    bins: tuple[XY, ...]
    layouts: tuple[Layout, ...]


def fits_in_opening(scene: SceneConfig, x: float, y: float, bin_xy: XY | None = None) -> bool:
    """A dropped object whose whole footprint is inside the bin's opening lands in it
    (the bin at ``bin_xy``, by default its configured centre)."""
    b, r = scene.bin, scene.object.radius
    bx, by = (b.x, b.y) if bin_xy is None else bin_xy
    return abs(x - bx) + r <= b.half_width - b.wall + H_EPS and abs(y - by) + r <= b.half_depth - b.wall + H_EPS


def touches_bin(scene: SceneConfig, x: float, y: float, bin_xy: XY | None = None) -> bool:
    """Does a dropped object's footprint overlap the bin's outer outline?"""
    b, r = scene.bin, scene.object.radius
    bx, by = (b.x, b.y) if bin_xy is None else bin_xy
    dx = max(abs(x - bx) - b.half_width, 0.0)
    dy = max(abs(y - by) - b.half_depth, 0.0)
    return math.hypot(dx, dy) < r - H_EPS


def clear_of_bin(scene: SceneConfig, obj: XY, bin_xy: XY) -> bool:
    """The bin leaves room for the gripper beside the object (``check_geometry``'s rule)."""
    b = scene.bin
    dx = max(abs(obj[0] - bin_xy[0]) - b.half_width, 0.0)
    dy = max(abs(obj[1] - bin_xy[1]) - b.half_depth, 0.0)
    return math.hypot(dx, dy) > scene.object.radius + scene.gripper.radius


def _interior_xy(scene: SceneConfig) -> list[XY]:
    """The lattice xy of the move targets, in lattice xy order (x major)."""
    nx, ny, _ = scene.counts()
    (x0, _), (y0, _), _ = scene.ranges()
    return [
        (round(x0 + ix * scene.step, 10), round(y0 + iy * scene.step, 10))
        for ix in range(1, nx - 1)
        for iy in range(1, ny - 1)
    ]


def drop_points(scene: SceneConfig, bin_xy: XY) -> list[XY]:
    """Lattice xy the gripper reaches from which a released object lands in the bin."""
    return [p for p in _interior_xy(scene) if fits_in_opening(scene, p[0], p[1], bin_xy)]


def object_positions(scene: SceneConfig) -> list[XY]:
    o = scene.object
    if scene.layout.object == "fixed":
        return [(o.x, o.y)]
    (x0, x1), (y0, y1), _ = scene.ranges()
    r = o.radius
    return [(x, y) for x, y in _interior_xy(scene) if x0 < x - r and x + r < x1 and y0 < y - r and y + r < y1]


def bin_positions(scene: SceneConfig) -> list[XY]:
    """The configured centre, or every centre a whole number of steps from it with
    the bin wholly inside the active space and at least one drop point."""
    b = scene.bin
    if scene.layout.bin == "fixed":
        return [(b.x, b.y)]
    (x0, x1), (y0, y1), _ = scene.ranges()
    step = scene.step

    def offsets(centre: float, half: float, lo: float, hi: float) -> range:
        first = math.ceil((lo + half - centre) / step - 1e-6)
        last = math.floor((hi - half - centre) / step + 1e-6)
        return range(first, last + 1)

    out = []
    for i in offsets(b.x, b.half_width, x0, x1):
        for j in offsets(b.y, b.half_depth, y0, y1):
            p = (round(b.x + i * step, 10), round(b.y + j * step, 10))
            if drop_points(scene, p):
                out.append(p)
    return out


def enumerate_layouts(scene: SceneConfig) -> LayoutSet:
    """Every valid (object, bin) pair, in a stable order. With both parts fixed,
    just the configured pair (``check_geometry`` has validated it)."""
    objects, bins = object_positions(scene), bin_positions(scene)
    if not scene.layout.random:
        return LayoutSet(tuple(bins), (Layout(0, objects[0], bins[0], 0),))
    pairs = [(o, k) for o in objects for k, b in enumerate(bins) if clear_of_bin(scene, o, b)]
    used = sorted({k for _, k in pairs})
    slot = {k: i for i, k in enumerate(used)}
    kept_bins = tuple(bins[k] for k in used)
    return LayoutSet(kept_bins, tuple(Layout(i, o, bins[k], slot[k]) for i, (o, k) in enumerate(pairs)))


def held_out_split(spec: LayoutSpec, n: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """``(training, held_out)`` layout indices: ``round(held_out * n)`` layouts (at
    least one when ``held_out > 0``, never all) chosen by a permutation seeded with
    ``split_seed``, each part in index order. Without a split every layout trains."""
    import numpy as np

    if spec.held_out <= 0 or n < 2:
        return tuple(range(n)), ()
    k = min(max(1, round(spec.held_out * n)), n - 1)
    held = sorted(int(i) for i in np.random.default_rng(spec.split_seed).permutation(n)[:k])
    return tuple(i for i in range(n) if i not in set(held)), tuple(held)


def observation_count(scene: SceneConfig, n_bins: int) -> int:
    """The size of the state space (``StateCodec.n``), from the settings alone."""
    nx, ny, nz = scene.counts()
    grasp_levels = max(int(round(scene.object.height / scene.step)) - 1, 0)
    n_object_codes = 2 * nx * ny + grasp_levels + len(TERMINAL_PLACES)
    return n_bins * nx * ny * nz * 2 * n_object_codes
