"""The scene: active space, lattice, start pose, object, bin and physics settings.

Defaults are the seed report's ``config.py`` (distances in metres, lattice step
0.02). Everything is a frozen dataclass; :func:`load_scene` reads the ``[scene]``
table of a TOML file and refuses impossible geometry with the field's name.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any, Mapping

from uarm_tui.settings import Range, build, config_table, setting, to_mapping, validate_ranges

POSITIVE = Range(0.0, None, lo_open=True)
NON_NEGATIVE = Range(0.0, None)
EPS = 1e-9


@dataclasses.dataclass(frozen=True)
class GripperSpec:
    """The gripper's fingers: a disc in the plane spanning ``[z, z + height]``."""

    radius: float = setting(0.008, "finger footprint radius, m", POSITIVE)
    height: float = setting(0.02, "finger length above the tip, m", POSITIVE)


@dataclasses.dataclass(frozen=True)
class ObjectSpec:
    """The standing cylinder to pick up; its centre must be on a target xy."""

    x: float = setting(-0.30, "centre x, m")
    y: float = setting(-0.10, "centre y, m")
    radius: float = setting(0.007, "cylinder radius, m", POSITIVE)
    height: float = setting(0.04, "cylinder height, m (a whole number of levels)", POSITIVE)
    mass: float = setting(0.05, "mass, kg", POSITIVE)


@dataclasses.dataclass(frozen=True)
class BinSpec:
    """An open-top square-ish bin: four walls around an opening."""

    x: float = setting(-0.23, "centre x, m")
    y: float = setting(-0.09, "centre y, m")
    half_width: float = setting(0.025, "outer half-size along x, m", POSITIVE)
    half_depth: float = setting(0.025, "outer half-size along y, m", POSITIVE)
    wall: float = setting(0.005, "wall thickness, m", POSITIVE)
    height: float = setting(0.08, "rim height, m (a whole number of levels)", POSITIVE)
    mass: float = setting(0.3, "mass, kg", POSITIVE)


@dataclasses.dataclass(frozen=True)
class PhysicsSpec:
    """How moves are simulated: fixed time step, speed, floor friction as damping."""

    substep: float = setting(0.002, "longest gripper travel per physics step, m", POSITIVE)
    speed: float = setting(0.1, "gripper speed, m/s", POSITIVE)
    damping: float = setting(1e-4, "fraction of velocity a body keeps after 1 s (floor friction)", Range(0.0, 1.0, True, True))
    settle_steps: int = setting(400, "most physics steps to let pushed bodies come to rest", Range(1, 100_000))
    rest_speed: float = setting(1e-4, "speed below which a body is at rest, m/s", POSITIVE)


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """Everything that defines the task; hashed into every saved table and replay."""

    step: float = setting(0.02, "lattice step, m", POSITIVE)
    x_range: tuple[float, float] = setting((-0.32, -0.20), "active space x min, max (m)")
    y_range: tuple[float, float] = setting((-0.12, -0.06), "active space y min, max (m)")
    z_range: tuple[float, float] = setting((0.00, 0.14), "active space z min, max (m)")
    start: tuple[float, float, float] = setting((-0.30, -0.10, 0.14), "gripper start position (m), on the lattice")
    max_actions: int = setting(100, "actions before an episode is truncated", Range(1, 100_000))
    gripper: GripperSpec = dataclasses.field(default_factory=GripperSpec)
    object: ObjectSpec = dataclasses.field(default_factory=ObjectSpec)
    bin: BinSpec = dataclasses.field(default_factory=BinSpec)
    physics: PhysicsSpec = dataclasses.field(default_factory=PhysicsSpec)

    def __post_init__(self) -> None:
        validate_ranges(self, prefix="scene.")
        check_geometry(self)

    def counts(self) -> tuple[int, int, int]:
        """Lattice points along x, y and z."""
        names = ("scene.x_range", "scene.y_range", "scene.z_range")
        return tuple(_count(r, self.step, n) for r, n in zip(self.ranges(), names))  # type: ignore[return-value]

    def ranges(self) -> tuple[tuple[float, float], ...]:
        return (self.x_range, self.y_range, self.z_range)

    def levels(self, length: float, name: str) -> int:
        """A height as a whole number of lattice levels."""
        n = length / self.step
        if abs(n - round(n)) > 1e-6 or round(n) < 1:
            raise ValueError(f"{name} = {length:g} must be a whole number (>= 1) of steps of {self.step:g}")
        return int(round(n))

    def to_dict(self) -> dict[str, Any]:
        return to_mapping(self)

    def digest(self) -> str:
        """A short stable hash: tables and replays made for another scene are refused."""
        blob = json.dumps(self.to_dict(), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]


def _count(rng: tuple[float, float], step: float, name: str) -> int:
    lo, hi = rng
    n = (hi - lo) / step
    if hi <= lo:
        raise ValueError(f"{name}: max ({hi:g}) must be greater than min ({lo:g})")
    if abs(n - round(n)) > 1e-6:
        raise ValueError(f"{name}: length {hi - lo:g} is not a whole number of steps of {step:g}")
    return int(round(n)) + 1


def _on_lattice(value: float, lo: float, step: float) -> bool:
    n = (value - lo) / step
    return abs(n - round(n)) < 1e-6


def check_geometry(s: SceneConfig) -> None:
    """Refuse scenes that cannot be simulated, naming the offending field (as its
    TOML key) and, where it helps, the valid values."""
    nx, ny, nz = s.counts()
    for name, n in zip(("scene.x_range", "scene.y_range", "scene.z_range"), (nx, ny, nz)):
        if n < 3:
            raise ValueError(f"{name} spans only {n} lattice points with scene.step = {s.step:g}; at least 3 are needed (moves go to interior points)")
    if nx * ny * nz > 1_000_000:
        raise ValueError(f"scene.step = {s.step:g} makes {nx * ny * nz:,} lattice points; at most 1,000,000 are supported")
    if abs(s.z_range[0]) > EPS:
        raise ValueError(f"scene.z_range starts at {s.z_range[0]:g}; it must start at 0 (the floor the object and the bin stand on)")
    for name, value, (lo, hi) in zip(("scene.start[0]", "scene.start[1]", "scene.start[2]"), s.start, s.ranges()):
        if not (lo - EPS <= value <= hi + EPS) or not _on_lattice(value, lo, s.step):
            raise ValueError(f"{name} = {value:g} is off the lattice (from {lo:g} to {hi:g} in steps of {s.step:g})")
    o, b = s.object, s.bin
    (x0, x1), (y0, y1), _ = s.ranges()
    s.levels(o.height, "scene.object.height")
    s.levels(b.height, "scene.bin.height")
    if not (x0 < o.x - o.radius and o.x + o.radius < x1 and y0 < o.y - o.radius and o.y + o.radius < y1):
        raise ValueError(
            f"scene.object at ({o.x:g}, {o.y:g}) with radius {o.radius:g} is outside the active space "
            f"(x from {x0:g} to {x1:g}, y from {y0:g} to {y1:g})"
        )
    ix, iy = (o.x - x0) / s.step, (o.y - y0) / s.step
    if not (_on_lattice(o.x, x0, s.step) and _on_lattice(o.y, y0, s.step)) or not (
        0.5 < ix < nx - 1.5 and 0.5 < iy < ny - 1.5
    ):
        raise ValueError(
            f"scene.object at ({o.x:g}, {o.y:g}) must stand on an interior lattice xy, where the gripper can reach "
            f"(x from {x0 + s.step:g} to {x1 - s.step:g}, y from {y0 + s.step:g} to {y1 - s.step:g}, in steps of {s.step:g})"
        )
    if b.wall * 2 >= min(b.half_width, b.half_depth) * 2:
        raise ValueError(f"scene.bin.wall = {b.wall:g} is too thick: the bin would have no opening")
    if not (x0 <= b.x - b.half_width and b.x + b.half_width <= x1 and y0 <= b.y - b.half_depth and b.y + b.half_depth <= y1):
        raise ValueError(
            f"scene.bin at ({b.x:g}, {b.y:g}), {2 * b.half_width:g} x {2 * b.half_depth:g}, does not fit inside the "
            f"active space (x from {x0:g} to {x1:g}, y from {y0:g} to {y1:g})"
        )
    if min(b.half_width, b.half_depth) - b.wall <= o.radius:
        raise ValueError("scene.bin opening is narrower than the object (scene.object.radius)")
    dx = max(abs(o.x - b.x) - b.half_width, 0.0)
    dy = max(abs(o.y - b.y) - b.half_depth, 0.0)
    if math.hypot(dx, dy) <= o.radius + s.gripper.radius:
        raise ValueError(
            f"scene.bin at ({b.x:g}, {b.y:g}) overlaps scene.object at ({o.x:g}, {o.y:g}) "
            "(leave room for the gripper between them)"
        )
    thinnest = min(b.wall, o.radius, s.gripper.radius)
    if s.physics.substep > thinnest:
        raise ValueError(
            f"scene.physics.substep = {s.physics.substep:g} is longer than the thinnest body "
            f"({thinnest:g}); moves could tunnel through walls"
        )


def scene_from_mapping(data: Mapping[str, Any], where: str | None = None) -> SceneConfig:
    return build(SceneConfig, data, where, prefix="scene.")


def load_scene(path: str | Path | None) -> SceneConfig:
    """The ``[scene]`` table of a TOML config file, or the default scene."""
    if path is None:
        return SceneConfig()
    return scene_from_mapping(config_table(path, "scene"), str(path))
