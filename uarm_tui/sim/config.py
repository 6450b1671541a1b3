"""The scene: active space, lattice, start pose, object, bin and physics settings.

Why it is built so: docs/architecture.md, "Module notes", ``sim/config.py``."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from typing import Any

from uarm_tui.settings import Choice, Range, register_table, setting, to_mapping, validate_ranges

POSITIVE = Range(0.0, None, lo_open=True)
NON_NEGATIVE = Range(0.0, None)
EPS = 1e-9

# What the program can do in seconds, not hours (docs/simulator.md, "Bounds"): every
# setting has a range, and these bound what the settings make together.
COORDINATE = Range(-1.0, 1.0)  # m: a uArm reaches about 0.35 m
BODY_SIZE = Range(0.001, 0.1)  # m: radii and wall thickness
LENGTH = Range(0.001, 1.0)  # m: heights and half-sizes
MASS = Range(0.001, 100.0)  # kg
MAX_LATTICE_POINTS = 10_000
MAX_MOVES = 1_000  # move actions: every planning step tries each one
MAX_OBSERVATIONS = 2_000_000_000  # fits a 32-bit index (checked by sim.factory.check_scene)
MAX_LAYOUTS = 400  # each is solved exactly before training (checked by sim.factory.check_scene)
MIN_SUBSTEP = 0.0005  # m: a move of the whole space stays a few thousand physics steps
MISSABLE_DEPTH = 1e-4  # m: the deepest overlap a contact can have and still fall between two physics steps
LAYOUT_MODE = Choice(("fixed", "random", "uniform"))
ACTION_SET = Choice(("lattice", "relative"))
OBSERVATION = Choice(("absolute", "egocentric", "features"))
OFFSETS = Choice(("centre", "target"))


@dataclasses.dataclass(frozen=True)
class GripperSpec:
    """The gripper's fingers: a disc in the plane spanning ``[z, z + height]``."""

    radius: float = setting(0.008, "finger footprint radius, m", BODY_SIZE)
    height: float = setting(0.02, "finger length above the tip, m", LENGTH)
    capture: float = setting(
        0.0,
        "how far off-centre, m, a standing object may be for the open fingers coming straight down to close "
        "around it, centring it (0: exactly centred, as on the lattice; uniform objects need at least step / sqrt 2)",
        Range(0.0, 0.05),
    )


@dataclasses.dataclass(frozen=True)
class ObjectSpec:
    """The standing cylinder to pick up; its centre must be on a target xy."""

    x: float = setting(-0.30, "centre x, m (inside the active space)")
    y: float = setting(-0.10, "centre y, m (inside the active space)")
    radius: float = setting(0.007, "cylinder radius, m", BODY_SIZE)
    height: float = setting(0.04, "cylinder height, m (a whole number of levels)", LENGTH)
    mass: float = setting(0.05, "mass, kg", MASS)


@dataclasses.dataclass(frozen=True)
class BinSpec:
    """An open-top square-ish bin: four walls around an opening."""

    x: float = setting(-0.23, "centre x, m (the bin inside the active space)")
    y: float = setting(-0.09, "centre y, m (the bin inside the active space)")
    half_width: float = setting(0.025, "outer half-size along x, m", LENGTH)
    half_depth: float = setting(0.025, "outer half-size along y, m", LENGTH)
    wall: float = setting(0.005, "wall thickness, m", BODY_SIZE)
    height: float = setting(0.08, "rim height, m (a whole number of levels)", LENGTH)
    mass: float = setting(0.3, "mass, kg", MASS)


@dataclasses.dataclass(frozen=True)
class PhysicsSpec:
    """How moves are simulated: fixed time step, speed, floor friction as damping."""

    substep: float = setting(0.002, "longest gripper travel per physics step, m", Range(MIN_SUBSTEP, 0.01))
    speed: float = setting(0.1, "gripper speed, m/s", Range(0.01, 10.0))
    damping: float = setting(1e-4, "fraction of velocity a body keeps after 1 s (floor friction)", Range(0.0, 1.0, True, True))
    settle_steps: int = setting(400, "most physics steps to let pushed bodies come to rest", Range(1, 10_000))
    rest_speed: float = setting(1e-4, "speed below which a body is at rest, m/s", Range(1e-6, 1.0))


@dataclasses.dataclass(frozen=True)
class LayoutSpec:
    """Where the object and the bin stand at the start of each episode: where the
    config puts them ("fixed"), or drawn from every valid place ("random")."""

    object: str = setting(
        "fixed",
        '"fixed", "random" (any lattice xy the gripper reaches straight down) or "uniform" (anywhere in a '
        "continuous range, a new draw every training episode: sim/uniform.py)",
        LAYOUT_MODE,
    )
    bin: str = setting(
        "fixed",
        '"fixed", "random" (any whole number of steps from scene.bin, inside the space) or "uniform" (anywhere inside the space)',
        LAYOUT_MODE,
    )
    held_out: float = setting(0.0, "share of the layouts kept out of training, for test --layouts held-out", Range(0.0, 0.9))
    split_seed: int = setting(0, "seed of the held-out split (which layouts are held out); uniform: of the check sample", Range(0, 2**32 - 1))
    checks: int = setting(
        60, "uniform layouts: how many sampled layouts the greedy checks and the stopping rule use", Range(1, MAX_LAYOUTS)
    )

    @property
    def random(self) -> bool:
        """Several start layouts (lattice or continuous)."""
        return self.object != "fixed" or self.bin != "fixed"

    @property
    def uniform(self) -> bool:
        """Continuous positions: a new layout every training episode."""
        return self.object == "uniform" or self.bin == "uniform"

    def to_dict(self) -> dict[str, Any]:
        """Plain data; the split keys only when there is a split (digests made
        before the split existed stay what they were)."""
        out = to_mapping(self)
        if not self.uniform:
            del out["checks"]
        if self.held_out == 0.0 and not self.uniform:
            del out["held_out"], out["split_seed"]
        return out


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """Everything that defines the task; hashed into every saved table and replay."""

    step: float = setting(0.02, "lattice step, m", Range(0.001, 0.1))
    x_range: tuple[float, float] = setting((-0.32, -0.20), "active space x min, max (m), within [-1, 1]")
    y_range: tuple[float, float] = setting((-0.12, -0.06), "active space y min, max (m), within [-1, 1]")
    z_range: tuple[float, float] = setting((0.00, 0.14), "active space z min, max (m), within [0, 1]")
    start: tuple[float, float, float] = setting((-0.30, -0.10, 0.14), "gripper start position (m), on the lattice")
    max_actions: int = setting(100, "actions before an episode is truncated", Range(1, 100_000))
    actions: str = setting("lattice", '"lattice" (move to any interior point, the report\'s) or "relative" (one step along an axis)', ACTION_SET)
    bin_sight: int = setting(0, "egocentric (and the features' egocentric novelty): before the grasp, see the bin only within this many steps (0: always)", Range(0, 1000))
    observation: str = setting(
        "absolute",
        '"absolute" (where everything is), "egocentric" (offsets from the gripper) or "features" '
        "(a float vector, for linear-q and dqn)",
        OBSERVATION,
    )
    offsets: str = setting(
        "centre",
        'features: the offsets to the object and the bin are to their centres ("centre") or, in whole steps, to '
        'the lattice xy the gripper grasps the object over and drops it from ("target": its nearest lattice xy, '
        "the bin's drop point nearest its centre)",
        OFFSETS,
    )
    gripper: GripperSpec = dataclasses.field(default_factory=GripperSpec)
    object: ObjectSpec = dataclasses.field(default_factory=ObjectSpec)
    bin: BinSpec = dataclasses.field(default_factory=BinSpec)
    physics: PhysicsSpec = dataclasses.field(default_factory=PhysicsSpec)
    layout: LayoutSpec = dataclasses.field(default_factory=LayoutSpec)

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
        """Plain data; ``layout`` only when it is not the default (all fixed), so
        the default scene's dict and digest are what they were before layouts."""
        out = to_mapping(self)
        if self.layout == LayoutSpec():
            del out["layout"]
        else:
            out["layout"] = self.layout.to_dict()
        for key, default in (("actions", "lattice"), ("observation", "absolute"), ("bin_sight", 0), ("offsets", "centre")):
            if out[key] == default:
                del out[key]
        if out["gripper"]["capture"] == 0.0:  # digests made before the setting stay what they were
            del out["gripper"]["capture"]
        return out

    @property
    def relative(self) -> bool:
        return self.actions == "relative"

    @property
    def continuous(self) -> bool:
        """Positions drawn from a continuous range (uniform layouts): no exact state
        repeats between training episodes."""
        return self.layout.uniform

    @property
    def egocentric(self) -> bool:
        return self.observation == "egocentric"

    @property
    def features(self) -> bool:
        """The observation is a float vector (``sim/features.py``), not a table index."""
        return self.observation == "features"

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
    for name, (lo, hi) in zip(("scene.x_range", "scene.y_range", "scene.z_range"), s.ranges()):
        if not (COORDINATE.contains(lo) and COORDINATE.contains(hi)):
            raise ValueError(f"{name} = [{lo:g}, {hi:g}] must lie within [-1, 1] m (a uArm reaches about 0.35 m)")
    nx, ny, nz = s.counts()
    for name, n in zip(("scene.x_range", "scene.y_range", "scene.z_range"), (nx, ny, nz)):
        if n < 3:
            raise ValueError(f"{name} spans only {n} lattice points with scene.step = {s.step:g}; at least 3 are needed (moves go to interior points)")
    if nx * ny * nz > MAX_LATTICE_POINTS:
        raise ValueError(
            f"scene.step = {s.step:g} makes {nx * ny * nz:,} lattice points ({nx} x {ny} x {nz}); "
            f"at most {MAX_LATTICE_POINTS:,} are supported (a larger step or a smaller space)"
        )
    moves = (nx - 2) * (ny - 2) * (nz - 2)
    if moves > MAX_MOVES and not s.relative:
        raise ValueError(
            f"scene.step = {s.step:g} makes {moves:,} move targets ({nx - 2} x {ny - 2} x {nz - 2} interior points); "
            f"at most {MAX_MOVES:,} are supported (a larger step, a smaller space, or scene.actions = \"relative\")"
        )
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
    if s.gripper.capture >= s.gripper.radius + o.radius - EPS:
        raise ValueError(
            f"scene.gripper.capture = {s.gripper.capture:g} must be less than the fingers' and the object's radii together "
            f"({s.gripper.radius + o.radius:g}): fingers that close around an object touch it on the way down beside it"
        )
    thinnest = min(b.wall, o.radius, s.gripper.radius)
    if s.physics.substep > thinnest:
        raise ValueError(
            f"scene.physics.substep = {s.physics.substep:g} is longer than the thinnest body "
            f"({thinnest:g}); moves could tunnel through walls"
        )
    longest = longest_substep(s)
    if s.physics.substep > longest + EPS:
        raise ValueError(
            f"scene.physics.substep = {s.physics.substep:g} could miss a contact deeper than {MISSABLE_DEPTH * 1000:g} mm "
            f"between two physics steps; with these bodies it must be in [{MIN_SUBSTEP:g}, {longest:.4g}]"
        )
    check_view(s)
    check_layout_modes(s)
    if s.offsets != "centre" and not s.features:
        raise ValueError(f'scene.offsets = "{s.offsets}" needs scene.observation = "features" (it shapes the feature vector)')


def least_bin_sight(s: SceneConfig) -> int:
    """The shortest ``bin_sight`` (lattice steps) at which no single move from out
    of sight can touch the bin: its half-size plus the fingers' radius, plus a step."""
    b = s.bin
    return math.ceil((max(b.half_width, b.half_depth) + s.gripper.radius) / s.step - 1e-6) + 1


def check_view(s: SceneConfig) -> None:
    if s.bin_sight and not (s.egocentric or s.features):
        raise ValueError(
            f"scene.bin_sight = {s.bin_sight} needs scene.observation = \"egocentric\" "
            "(or \"features\", where what the gripper sees keys the function learners' egocentric novelty)"
        )
    least = least_bin_sight(s)
    if 0 < s.bin_sight < least:
        raise ValueError(
            f"scene.bin_sight = {s.bin_sight} is within one move of the bin; use 0 (always seen) or at least {least} "
            "(so that a bin out of sight cannot be touched by the next move)"
        )


def longest_substep(s: SceneConfig) -> float:
    """The longest substep at which no contact deeper than ``MISSABLE_DEPTH`` can fall
    between two physics steps: a disc passing a rounded corner of radius ``R`` (the
    sum of the two bodies' radii) between samples ``d`` apart overlaps it by at most
    ``d**2 / (8 R)`` unseen."""
    g, o, b = s.gripper, s.object, s.bin
    tightest = min(g.radius + b.wall / 2, g.radius + o.radius, o.radius + b.wall / 2)
    return math.sqrt(8 * tightest * MISSABLE_DEPTH)


def check_layout_modes(s: SceneConfig) -> None:
    lay = s.layout
    if lay.held_out and not lay.random:
        raise ValueError(
            f"scene.layout.held_out = {lay.held_out:g} needs random layouts (scene.layout.object or bin = \"random\")"
        )
    if not lay.uniform:
        return
    if "random" in (lay.object, lay.bin):
        raise ValueError(
            f"scene.layout mixes \"random\" and \"uniform\" (object = {lay.object}, bin = {lay.bin}); "
            "use \"uniform\" or \"fixed\" for the other"
        )
    if lay.held_out:
        raise ValueError(
            f"scene.layout.held_out = {lay.held_out:g}: uniform layouts draw a new layout every training episode, so "
            "none repeats; test --layouts N measures the policy on N unseen ones"
        )
    if not s.features:
        raise ValueError(
            f"scene.layout.{'object' if lay.object == 'uniform' else 'bin'} = \"uniform\" puts it anywhere in a "
            'continuous range, which no table can hold: use scene.observation = "features" (linear-q, dqn)'
        )
    least = s.step / math.sqrt(2)
    if lay.object == "uniform" and s.gripper.capture < least - EPS:
        raise ValueError(
            f"scene.gripper.capture = {s.gripper.capture:g} is less than half a lattice diagonal ({least:.4g} m with "
            f"scene.step = {s.step:g}): an object between lattice points could not be grasped"
        )


register_table("scene", SceneConfig)
