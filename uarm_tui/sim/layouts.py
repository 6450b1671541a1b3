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

import bisect
import collections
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


def outline_distance(scene: SceneConfig, p: XY, bin_xy: XY) -> float:
    """How far the point ``p`` is from the bin's outer outline (0 inside it), the bin at ``bin_xy``."""
    b = scene.bin
    dx = max(abs(p[0] - bin_xy[0]) - b.half_width, 0.0)
    dy = max(abs(p[1] - bin_xy[1]) - b.half_depth, 0.0)
    return math.hypot(dx, dy)


def touches_bin(scene: SceneConfig, x: float, y: float, bin_xy: XY | None = None) -> bool:
    """Does a dropped object's footprint overlap the bin's outer outline?"""
    b = scene.bin
    return outline_distance(scene, (x, y), (b.x, b.y) if bin_xy is None else bin_xy) < scene.object.radius - H_EPS


def clear_of_bin(scene: SceneConfig, obj: XY, bin_xy: XY) -> bool:
    """The bin leaves room for the gripper beside the object (``check_geometry``'s rule)."""
    return outline_distance(scene, obj, bin_xy) > scene.object.radius + scene.gripper.radius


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


def _axes(scene: SceneConfig) -> tuple[list[float], list[float]]:
    """The interior lattice x and y (``_interior_xy`` is their product, rounded alike)."""
    nx, ny, _ = scene.counts()
    (x0, _), (y0, _), _ = scene.ranges()
    return (
        [round(x0 + ix * scene.step, 10) for ix in range(1, nx - 1)],
        [round(y0 + iy * scene.step, 10) for iy in range(1, ny - 1)],
    )


def _object_axes(scene: SceneConfig) -> tuple[list[float], list[float]]:
    """The object's x and y: its positions are their product (x major)."""
    o = scene.object
    if scene.layout.object == "fixed":
        return [o.x], [o.y]
    (x0, x1), (y0, y1), _ = scene.ranges()
    r = o.radius
    xs, ys = _axes(scene)
    return [x for x in xs if x0 < x - r and x + r < x1], [y for y in ys if y0 < y - r and y + r < y1]


def _fits_along(points: list[float], centre: float, r: float, inner_half: float) -> bool:
    """Is one of ``points`` (sorted) inside the opening along one axis (``fits_in_opening``'s
    test for that axis)? Only the two nearest the centre can be: the distance grows away from it."""
    k = bisect.bisect_left(points, centre)
    return any(abs(p - centre) + r <= inner_half + H_EPS for p in points[max(k - 1, 0):k + 1])


def _bin_axes(scene: SceneConfig) -> tuple[list[float], list[float]]:
    """The bin's x and y: its positions are their product (x major). A drop point is
    an interior lattice xy inside the opening along both axes, so a centre has one
    exactly when each of its coordinates has one along its axis."""
    b = scene.bin
    if scene.layout.bin == "fixed":
        return [b.x], [b.y]
    (x0, x1), (y0, y1), _ = scene.ranges()
    step, r = scene.step, scene.object.radius
    xs, ys = _axes(scene)

    def along(centre: float, half: float, lo: float, hi: float, points: list[float]) -> list[float]:
        first = math.ceil((lo + half - centre) / step - 1e-6)
        last = math.floor((hi - half - centre) / step + 1e-6)
        out = [round(centre + i * step, 10) for i in range(first, last + 1)]
        return [c for c in out if _fits_along(points, c, r, half - b.wall)]

    return along(b.x, b.half_width, x0, x1, xs), along(b.y, b.half_depth, y0, y1, ys)


def object_positions(scene: SceneConfig) -> list[XY]:
    ox, oy = _object_axes(scene)
    return [(x, y) for x in ox for y in oy]


def bin_positions(scene: SceneConfig) -> list[XY]:
    """The configured centre, or every centre a whole number of steps from it with
    the bin wholly inside the active space and at least one drop point."""
    bx, by = _bin_axes(scene)
    return [(x, y) for x in bx for y in by]


def _near(objects: list[float], bins: list[float], half: float, reach: float) -> collections.Counter[float]:
    """How many (object, bin) coordinate pairs along one axis leave each gap ``<= reach``
    (the gap: ``clear_of_bin``'s distance from the object to the bin's side along this
    axis); pairs farther apart are clear whatever the other axis. ``bins`` is sorted."""
    gaps: collections.Counter[float] = collections.Counter()
    for o in objects:
        lo = bisect.bisect_left(bins, o - half - reach - 1e-9)
        hi = bisect.bisect_right(bins, o + half + reach + 1e-9)
        for c in bins[lo:hi]:
            gap = max(abs(o - c) - half, 0.0)
            if gap <= reach:
                gaps[gap] += 1
    return gaps


def count_layouts(scene: SceneConfig) -> int:
    """``len(enumerate_layouts(scene).layouts)`` without building any list of layouts
    or positions: the object's and the bin's positions are products of one list per
    axis, and only pairs close along both axes can be too close (``clear_of_bin``), so
    the work grows with the lattice's side, not with the layouts (millions of them
    are counted in milliseconds, and a scene that makes too many is refused at once)."""
    if not scene.layout.random:
        return 1
    (ox, oy), (bx, by) = _object_axes(scene), _bin_axes(scene)
    b, reach = scene.bin, scene.object.radius + scene.gripper.radius
    near_x, near_y = _near(ox, bx, b.half_width, reach), _near(oy, by, b.half_depth, reach)
    too_close = sum(
        kx * ky for gx, kx in near_x.items() for gy, ky in near_y.items() if not math.hypot(gx, gy) > reach
    )
    return len(ox) * len(oy) * len(bx) * len(by) - too_close


def enumerate_layouts(scene: SceneConfig) -> LayoutSet:
    """Every valid (object, bin) pair, in a stable order. With both parts fixed,
    just the configured pair (``check_geometry`` has validated it). Lattice
    layouts only: ``sim.uniform.candidate_layouts`` serves every scene."""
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
