"""The carried object's clearance over the bin's walls, for every carried move.

The simulator lets a held cylinder's base pass exactly level with the rim of
the bin (its physics ignores a contact of zero depth); a real arm, with its
backlash and its calibration, would catch the wall. So every move made while
the object is held is checked along its whole straight path: wherever the
cylinder comes within ``[robot] clearance`` of a wall, seen from above, its
base must be at least ``clearance`` above the wall's top. Everything is in the
scene's frame (metres); the path is sampled every ``SAMPLE_M`` and, between two
samples, the lower end counts (the height is linear along a move), so a wall
narrower than a sample cannot slip between two of them.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Sequence

SAMPLE_M = 0.0005  # 0.5 mm along the path


@dataclasses.dataclass(frozen=True)
class Shortfall:
    """A carried move that comes closer to a wall than the clearance allows."""

    step: int  # the episode's step (1-based), as the listing numbers it
    label: str
    gap: float  # m: the base's height over the wall's top where it passes over it (negative: below)
    where: tuple[float, float, float]  # the object's base there, scene m


def _to_bin(x: float, y: float, pose: Sequence[float]) -> tuple[float, float]:
    """A scene point in the bin's own frame (centred, axis-aligned with its walls)."""
    dx, dy = x - pose[0], y - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (c * dx + s * dy, -s * dx + c * dy)


def _near_wall(x: float, y: float, reach: float, bin_spec: Any, pose: Sequence[float]) -> bool:
    """Whether a disc of radius ``reach`` at (x, y) overlaps the bin's walls, seen from above."""
    u, v = _to_bin(x, y, pose)
    hw, hd = bin_spec.half_width, bin_spec.half_depth
    outside = math.hypot(max(abs(u) - hw, 0.0), max(abs(v) - hd, 0.0))
    if outside > reach:
        return False  # clear of the bin's outline
    inner_w, inner_d = hw - bin_spec.wall, hd - bin_spec.wall
    return not (abs(u) + reach < inner_w and abs(v) + reach < inner_d)  # not wholly inside the opening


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


def first_shortfall(steps: Iterable[Any], start: Sequence[float], scene: Any, clearance: float) -> Shortfall | None:
    """The first carried move whose object passes within ``clearance`` of a wall (None: all clear).

    ``steps`` are step records (``label``, ``gripper``, ``holding``, ``object``, ``bin``); a move is
    carried when the object was held before it."""
    here: Sequence[float] = start
    hang: float | None = None  # how far the held object's base hangs below the tip; None: nothing held
    pose: Sequence[float] = ()  # where the bin stood before the move
    for k, rec in enumerate(steps, start=1):
        if rec.label not in ("engage", "disengage") and hang is not None:
            found = shortfall_of_move(here, rec.gripper, hang, pose, scene, clearance)
            if found is not None and found[0] < clearance - 1e-9:
                return Shortfall(k, rec.label, found[0], found[1])
        here, pose = rec.gripper, rec.bin
        hang = (rec.gripper[2] - rec.object[2]) if rec.holding and rec.object is not None else None
    return None
