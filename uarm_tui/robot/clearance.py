"""The carried object's clearance over the bin's walls, for every carried move.

The simulator lets a held cylinder's base pass exactly level with the rim of
the bin (its physics ignores a contact of zero depth); a real arm, with its
backlash and its calibration, would catch the wall. So every move made while
the object is held is checked along its whole straight path: wherever the
cylinder comes within ``[robot] clearance`` of a wall, seen from above, its
base must be at least ``clearance`` above the wall's top. Everything is in the
scene's frame (metres); the path is sampled every ``SAMPLE_M`` and, between two
samples, the lower end counts (the height is linear along a move), so a wall
narrower than a sample cannot slip between two of them. The path is the one
the program takes (:mod:`uarm_tui.robot.path`), lifts included
(:mod:`uarm_tui.robot.lift` finds them).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Mapping, Sequence

from uarm_tui.robot.path import Leg, step_paths

SAMPLE_M = 0.0005  # 0.5 mm along the path
TOLERANCE_M = 1e-9  # float rounding: a gap this much short of the clearance still meets it


@dataclasses.dataclass(frozen=True)
class Shortfall:
    """A carried move that comes closer to a wall than the clearance allows."""

    step: int  # the episode's step (1-based), as the listing numbers it
    label: str
    gap: float  # m: the base's height over the wall's top where it passes over it (negative: below)
    where: tuple[float, float, float]  # the object's base there, scene m


def to_bin(x: float, y: float, pose: Sequence[float]) -> tuple[float, float]:
    """A scene point in the bin's own frame (centred, axis-aligned with its walls)."""
    dx, dy = x - pose[0], y - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (c * dx + s * dy, -s * dx + c * dy)


def _near_wall(x: float, y: float, reach: float, bin_spec: Any, pose: Sequence[float]) -> bool:
    """Whether a disc of radius ``reach`` at (x, y) overlaps the bin's walls, seen from above."""
    u, v = to_bin(x, y, pose)
    hw, hd = bin_spec.half_width, bin_spec.half_depth
    outside = math.hypot(max(abs(u) - hw, 0.0), max(abs(v) - hd, 0.0))
    if outside > reach:
        return False  # clear of the bin's outline
    inner_w, inner_d = hw - bin_spec.wall, hd - bin_spec.wall
    return not (abs(u) + reach < inner_w and abs(v) + reach < inner_d)  # not wholly inside the opening


def opening_spare(x: float, y: float, radius: float, bin_spec: Any, pose: Sequence[float]) -> float:
    """How far a disc of ``radius`` at (x, y) stays inside the bin's opening, seen from above, m
    (positive: wholly inside, with that much to spare to the nearest inner wall)."""
    u, v = to_bin(x, y, pose)
    return min(bin_spec.half_width - bin_spec.wall - abs(u) - radius, bin_spec.half_depth - bin_spec.wall - abs(v) - radius)


def shortfall_of_move(
    start: Sequence[float], end: Sequence[float], hang: float, pose: Sequence[float], scene: Any, clearance: float,
) -> tuple[float, tuple[float, float, float]] | None:
    """The smallest gap over the walls along a carried move's straight path (gripper tip from ``start``
    to ``end``, the object's base ``hang`` below it), with where it is; None if it never passes over them."""
    reach = scene.object.radius + clearance
    top = scene.bin.height
    n = max(1, math.ceil(math.dist(start[:2], end[:2]) / SAMPLE_M))
    z_of = [start[2] + (end[2] - start[2]) * k / n - hang for k in range(n + 1)]
    worst: tuple[float, tuple[float, float, float]] | None = None
    for k in range(n + 1):
        t = k / n
        x, y = start[0] + (end[0] - start[0]) * t, start[1] + (end[1] - start[1]) * t
        if not _near_wall(x, y, reach, scene.bin, pose):
            continue
        low = min(z_of[max(k - 1, 0)], z_of[k], z_of[min(k + 1, n)])
        if worst is None or low - top < worst[0]:
            worst = (low - top, (x, y, low))
    return worst


def hang_of(before: Any) -> float | None:
    """How far the held object's base hangs below the tip after the record ``before`` (None: nothing held)."""
    if before is None or not before.holding or before.object is None:
        return None
    return before.gripper[2] - before.object[2]


def carried_gap(
    legs: Iterable[Leg], before: Any, scene: Any, clearance: float,
) -> tuple[float, tuple[float, float, float]] | None:
    """The smallest gap over the walls along a move's legs, with where it is; None if the move is not
    carried (nothing held after ``before``, the previous record) or never passes over the walls."""
    hang = hang_of(before)
    if hang is None:
        return None
    worst = None
    for leg in legs:
        found = shortfall_of_move(leg.start, leg.end, hang, before.bin, scene, clearance)
        if found is not None and (worst is None or found[0] < worst[0]):
            worst = found
    return worst


def is_short(found: tuple[float, Any] | None, clearance: float) -> bool:
    return found is not None and found[0] < clearance - TOLERANCE_M


def first_shortfall(
    steps: Iterable[Any], start: Sequence[float], scene: Any, clearance: float, lifts: Mapping[int, float] | None = None,
) -> Shortfall | None:
    """The first carried move whose object passes within ``clearance`` of a wall (None: all clear).

    ``steps`` are step records (``label``, ``gripper``, ``holding``, ``object``, ``bin``); a move is
    carried when the object was held before it. ``lifts`` (mm per step) raise moves as the program does."""
    for path in step_paths(steps, start, lifts):
        found = carried_gap(path.legs, path.before, scene, clearance)
        if is_short(found, clearance):
            return Shortfall(path.step, path.rec.label, found[0], found[1])  # type: ignore[index]
    return None
