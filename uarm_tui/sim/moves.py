"""A straight move's geometry: the height windows, its substeps and its recorded path.

Pure arithmetic on metres and fractions of the move (docs/simulator.md, "The physics")."""

from __future__ import annotations

import functools
import math

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.interface import MAX_PATH_POINTS

__all__ = ["Point", "Window", "Substep", "H_EPS", "SNAP", "height_windows", "filter_cuts", "filters_vary",
           "move_schedule", "substeps", "thinned", "straight_path"]

Point = tuple[float, float, float]
Window = tuple[float, float]
# (start, end, k, z): the substep's ends as fractions of the move, the equal substep's
# index at its end (0 inside a split one), the tip height whose filters it steps with
Substep = tuple[float, float, int, float]
H_EPS = 1e-9  # m: heights closer than this are equal (resting on a rim is no contact)
SNAP = 1e-7  # m of travel: a height crossing this close to a substep's end splits no substep


def height_windows(scene: SceneConfig, hang: float) -> tuple[Window, Window, Window]:
    """Open intervals of tip height ``z`` in which the fingers overlap the bin's and
    the object's height ranges, and a held object (``hang`` below the tip) overlaps
    the bin's. Overlap is open: resting on a rim is no contact."""
    gh, oh, bh = scene.gripper.height, scene.object.height, scene.bin.height
    return (H_EPS - gh, bh - H_EPS), (H_EPS - gh, oh - H_EPS), (hang + H_EPS - oh, hang + bh - H_EPS)


def filter_cuts(windows: tuple[Window, ...], hang: float | None) -> tuple[float, ...]:
    """The tip heights where a filter changes: every window's ends, and a held object's floor."""
    return tuple(c for w in windows for c in w) + (() if hang is None else (hang,))


def filters_vary(sz: float, tz: float, windows: tuple[Window, ...]) -> bool:
    """Whether any window boundary lies between the two ends of a move (z is monotone)."""
    return any((lo < sz < hi) != (lo < tz < hi) or (sz <= lo) != (tz <= lo) for lo, hi in windows)


def move_schedule(sz: float, tz: float, n: int, length: float, cuts: tuple[float, ...]) -> list[tuple[float, float, int]]:
    """The substeps of a move as ``(start, end, k)`` fractions of the move: the ``n``
    equal substeps, each split where the tip's height crosses one of ``cuts``
    (``k`` is the equal substep's index at its end, 0 inside a split one). A
    crossing within ``SNAP`` of a substep's end moves there instead."""
    dz = tz - sz
    extra: list[float] = []
    if dz != 0.0:
        for c in cuts:
            f = (c - sz) / dz
            if 0.0 < f < 1.0:
                k = round(f * n)
                if abs(f - k / n) * length > SNAP:
                    extra.append(f)
    extra.sort()
    out: list[tuple[float, float, int]] = []
    prev = 0.0
    j = 0
    for k in range(1, n + 1):
        end = k / n
        while j < len(extra) and extra[j] < end:
            if extra[j] > prev:
                out.append((prev, extra[j], 0))
                prev = extra[j]
            j += 1
        out.append((prev, end, k))
        prev = end
    return out


def substeps(start: Point, target: Point, n: int, cuts: tuple[float, ...] | None, at_end: bool) -> list[Substep]:
    """The substeps a move is stepped in. ``cuts`` given: split at every crossing of
    them, each piece with the filters of its middle height. Otherwise the ``n``
    equal substeps, with the filters of each one's end height (``at_end``) or of
    the start height (a move whose filters never change)."""
    sz, dz = start[2], target[2] - start[2]
    if cuts is not None:
        schedule = move_schedule(sz, target[2], n, math.dist(start, target), cuts)
        return [(f0, f1, k, sz + dz * (f0 + f1) / 2) for f0, f1, k in schedule]
    return [((k - 1) / n, k / n, k, sz + dz * k / n if at_end else sz) for k in range(1, n + 1)]


@functools.lru_cache(maxsize=None)
def thinned(n: int) -> frozenset[int]:
    """Substep indices to record: at most MAX_PATH_POINTS - 1 of them, always the last."""
    stride = max(1, math.ceil(n / (MAX_PATH_POINTS - 1)))
    return frozenset(list(range(stride, n, stride)) + [n])


def straight_path(start: Point, target: Point, keep: frozenset[int], n: int) -> list[Point]:
    """The gripper at the recorded substeps of a contact-free move, ending on ``target``."""
    sx, sy, sz = start
    tx, ty, tz = target
    dz = tz - sz
    path = [start]
    for k in _sorted(keep):
        f = k / n
        path.append((sx + (tx - sx) * f, sy + (ty - sy) * f, sz + dz * k / n))
    path[-1] = target
    return path


@functools.lru_cache(maxsize=None)
def _sorted(keep: frozenset[int]) -> tuple[int, ...]:
    return tuple(sorted(keep))
