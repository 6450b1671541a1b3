"""The Pymunk world: a top-down plane with discrete heights ("2D plus height").

Units inside Pymunk are millimetres (Pymunk's default slop and tolerances suit
that scale); everything outside this module is in metres.

* The gripper is a kinematic body; the object and the bin are dynamic bodies
  with mass. There is no gravity in the plane; ``damping`` stands in for floor
  friction so pushed bodies come to rest.
* A move is a straight line travelled at constant speed in fixed time steps,
  each at most ``physics.substep`` long, so nothing tunnels through a wall.
* Each shape has a height range. At every substep the moving shapes' collision
  filters admit only the bodies whose height range they overlap at that moment.
* An open gripper descending vertically onto the object's xy closes around it
  (no contact); any other contact at the object's height knocks it over, and
  any contact with the bin displaces it.

Speed without losing exactness: every non-terminal action is contact-free
(a contact always topples the object or displaces the bin). So every move
first runs in a reusable Pymunk space in which contacts are detected but not
resolved. The first time a contact would be resolved, the whole move is run
again in a freshly built space, from the same exact start, with contacts
resolved and bodies left to settle. Terminal outcomes therefore never depend
on earlier episodes.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Callable

import pymunk

from uarm_tui.sim.config import SceneConfig

try:  # Chipmunk's own calls: pymunk's wrappers add ~2 us of bookkeeping per step (for
    # adding/removing bodies during a step, which this module never does) and build
    # a Vec2d per velocity read.
    from pymunk._chipmunk import lib as _cp

    _RAW_STEP = _cp.cpSpaceStep
    _RAW_VELOCITY = _cp.cpBodyGetVelocity
    _RAW_SPIN = _cp.cpBodyGetAngularVelocity
except (ImportError, AttributeError):  # pragma: no cover - other pymunk builds
    _RAW_STEP = _RAW_VELOCITY = _RAW_SPIN = None

MM = 1000.0
GRIPPER, OBJECT, HELD_OBJECT, BIN = 1, 2, 3, 4  # collision types
CAT = {GRIPPER: 1, OBJECT: 2, HELD_OBJECT: 4, BIN: 8}  # filter category bits
Point = tuple[float, float, float]
MAX_PATH_POINTS = 30
H_EPS = 1e-9  # m: heights closer than this are equal (resting on a rim is no contact)
Window = tuple[float, float]


def height_windows(scene: SceneConfig, hang: float) -> tuple[Window, Window, Window]:
    """Open intervals of tip height ``z`` in which the fingers overlap the bin's and
    the object's height ranges, and a held object (``hang`` below the tip) overlaps
    the bin's. Overlap is open: resting on a rim is no contact."""
    gh, oh, bh = scene.gripper.height, scene.object.height, scene.bin.height
    return (H_EPS - gh, bh - H_EPS), (H_EPS - gh, oh - H_EPS), (hang + H_EPS - oh, hang + bh - H_EPS)


def filters_vary(sz: float, tz: float, windows: tuple[Window, ...]) -> bool:
    """Whether any window boundary lies between the two ends of a move (z is monotone)."""
    return any((lo < sz < hi) != (lo < tz < hi) or (sz <= lo) != (tz <= lo) for lo, hi in windows)


@dataclasses.dataclass(frozen=True)
class MoveResult:
    """What a move did. Positions in metres; ``path`` is the gripper as the physics
    substeps saw it, thinned to at most ``MAX_PATH_POINTS`` points."""

    path: tuple[Point, ...]
    knocked: bool
    bin_hit: bool
    object_xy: tuple[float, float] | None
    bin_pose: tuple[float, float, float]


class _Rig:
    """One Pymunk space with its bodies and the contact bookkeeping of a move."""

    def __init__(self, scene: SceneConfig, holding: bool, resolve: bool) -> None:
        self.scene = scene
        self.resolve = resolve
        self.space = space = pymunk.Space()
        space.damping = scene.physics.damping
        g, o, b = scene.gripper, scene.object, scene.bin
        self.gripper = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.finger = finger = pymunk.Circle(self.gripper, g.radius * MM)
        finger.collision_type = GRIPPER
        space.add(self.gripper, finger)
        self.object: pymunk.Body | None = None
        self.held: pymunk.Circle | None = None
        if holding:
            self.held = held = pymunk.Circle(self.gripper, o.radius * MM)
            held.collision_type = HELD_OBJECT
            space.add(held)
        else:
            self.object = pymunk.Body(o.mass, pymunk.moment_for_circle(o.mass, 0, o.radius * MM))
            shape = pymunk.Circle(self.object, o.radius * MM)
            shape.collision_type = OBJECT
            shape.filter = pymunk.ShapeFilter(categories=CAT[OBJECT])
            shape.friction = 0.5
            space.add(self.object, shape)
        hx, hy = (b.half_width - b.wall / 2) * MM, (b.half_depth - b.wall / 2) * MM
        self.bin = pymunk.Body(b.mass, pymunk.moment_for_box(b.mass, (2 * hx, 2 * hy)))
        self.bin.position = (b.x * MM, b.y * MM)
        corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        walls = [pymunk.Segment(self.bin, corners[i], corners[(i + 1) % 4], b.wall / 2 * MM) for i in range(4)]
        for w in walls:
            w.collision_type = BIN
            w.filter = pymunk.ShapeFilter(categories=CAT[BIN])
            w.friction = 0.5
        space.add(self.bin, *walls)
        # per-move state (hang and surround shape the height filters; the rest is
        # written by the contact handler)
        self.hang = 0.0
        self.surround = False
        self.contact = False
        self.knocked = False
        self.bin_hit = False
        # the height filters admit only pairs whose height ranges overlap, so the
        # first touch of an admitted pair is a contact. One handler for every pair
        # (registering one costs a fraction of four): the possible pairs are
        # fingers-object, fingers-bin, held object-bin and object-bin.
        space.on_collision(None, None, begin=self._touch)

    def _touch(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        """A standing object in a contact is knocked over; a bin in one is displaced."""
        self.contact = True
        if self.resolve:
            a, b = arbiter.shapes
            kinds = (a.collision_type, b.collision_type)
            self.knocked |= OBJECT in kinds
            self.bin_hit |= BIN in kinds
        arbiter.process_collision = self.resolve

    # --- running a move -----------------------------------------------------------
    def place(self, start: Point, object_xy: tuple[float, float] | None) -> None:
        self.gripper.position = (start[0] * MM, start[1] * MM)
        self.gripper.velocity = (0.0, 0.0)
        if self.object is not None and object_xy is not None:
            self.object.position = (object_xy[0] * MM, object_xy[1] * MM)
        self.contact = self.knocked = self.bin_hit = False

    def _mask_at(self, z: float, w: tuple[tuple[float, float], ...]) -> tuple[int, int]:
        finger = (CAT[BIN] if w[0][0] < z < w[0][1] else 0) | (
            CAT[OBJECT] if not self.surround and w[1][0] < z < w[1][1] else 0
        )
        held = CAT[BIN] if self.held is not None and w[2][0] < z < w[2][1] else 0
        return finger, held

    def _set_masks(self, masks: tuple[int, int]) -> None:
        self.finger.filter = pymunk.ShapeFilter(categories=CAT[GRIPPER], mask=masks[0])
        if self.held is not None:
            self.held.filter = pymunk.ShapeFilter(categories=CAT[HELD_OBJECT], mask=masks[1])

    def run(self, start: Point, target: Point, keep: frozenset[int], n: int, dt: float) -> list[Point] | None:
        """Step the move; ``None`` if a contact needs resolving (fast rig only).

        Height ranges act as a broad phase: a shape's filter admits only the bodies
        whose height range it overlaps at that substep. Since the tip height changes
        monotonically along a move, the filters need updating only where a side
        changes, and not at all when start and end are on the same side."""
        sx, sy, sz = start
        tx, ty, tz = target
        dz = tz - sz
        self.gripper.velocity = ((tx - sx) * MM / (n * dt), (ty - sy) * MM / (n * dt))
        path: list[Point] = [start]
        step, handle, resolve = _stepper(self.space), self.space._space, self.resolve
        windows = height_windows(self.scene, self.hang)
        current = self._mask_at(sz, windows)
        self._set_masks(current)
        # z is monotone along a move, so if no window lies between the two ends
        # (each end inside it or both on the same side) the filters never change
        varies = filters_vary(sz, tz, windows)
        for k in range(1, n + 1):  # the tip height at substep k is sz + dz * k / n
            if varies:
                masks = self._mask_at(sz + dz * k / n, windows)
                if masks != current:
                    self._set_masks(masks)
                    current = masks
            step(handle, dt)
            if not resolve and self.contact:
                return None
            if resolve and k in keep:
                p = self.gripper.position
                path.append((p.x / MM, p.y / MM, sz + dz * k / n))
        self.gripper.velocity = (0.0, 0.0)
        self.gripper.position = (tx * MM, ty * MM)
        if not resolve:  # the kinematic body's positions, without a round trip through pymunk
            return straight_path(start, target, keep, n)
        path[-1] = target
        return path

    def forget_contacts(self, dt: float) -> None:
        """After an aborted move, part the shapes and step until Chipmunk drops the
        ignored contact from its cache, so it cannot hide a contact in a later move."""
        self.gripper.velocity = (0.0, 0.0)
        self.gripper.position = (1e9, 1e9)
        step, handle = _stepper(self.space), self.space._space
        for _ in range(self.space.collision_persistence + 2):
            step(handle, dt)

    def settle(self, dt: float) -> None:
        """Let pushed bodies slide to rest (floor friction is the space's damping);
        rest is checked every 4 steps."""
        rest = self.scene.physics.rest_speed * MM
        bodies = [b for b in (self.object, self.bin) if b is not None]
        at_rest = _at_rest_check(bodies, rest)
        step, handle = _stepper(self.space), self.space._space
        for i in range(self.scene.physics.settle_steps):
            if i % 4 == 0 and at_rest():
                break
            step(handle, dt)

    def bin_pose(self) -> tuple[float, float, float]:
        p = self.bin.position
        return (p.x / MM, p.y / MM, self.bin.angle)


def _stepper(space: pymunk.Space) -> Callable[[Any, float], None]:
    """``step(handle, dt)``: Chipmunk's step where available, else pymunk's."""
    if _RAW_STEP is not None:
        return _RAW_STEP
    return lambda handle, dt: space.step(dt)  # pragma: no cover - other pymunk builds


def _at_rest_check(bodies: list[pymunk.Body], rest: float) -> Callable[[], bool]:
    """``at_rest()``: every body slower than ``rest`` and turning slower than 1e-4 rad/s.
    The speed is computed exactly as pymunk's ``Vec2d.length`` does."""
    if _RAW_VELOCITY is None:  # pragma: no cover - other pymunk builds
        return lambda: all(b.velocity.length < rest and abs(b.angular_velocity) < 1e-4 for b in bodies)
    handles = [b._body for b in bodies]
    velocity, spin, sqrt = _RAW_VELOCITY, _RAW_SPIN, math.sqrt

    def at_rest() -> bool:
        for h in handles:
            v = velocity(h)
            if not (sqrt(v.x**2 + v.y**2) < rest and abs(spin(h)) < 1e-4):
                return False
        return True

    return at_rest


def straight_path(start: Point, target: Point, keep: frozenset[int], n: int) -> list[Point]:
    """The gripper at the recorded substeps of a contact-free move, ending on ``target``."""
    sx, sy, sz = start
    tx, ty, tz = target
    dz = tz - sz
    path = [start]
    for k in sorted(keep):
        f = k / n
        path.append((sx + (tx - sx) * f, sy + (ty - sy) * f, sz + dz * k / n))
    path[-1] = target
    return path


@functools.lru_cache(maxsize=None)
def _thinned(n: int) -> frozenset[int]:
    """Substep indices to record: at most MAX_PATH_POINTS - 1 of them, always the last."""
    stride = max(1, math.ceil(n / (MAX_PATH_POINTS - 1)))
    return frozenset(list(range(stride, n, stride)) + [n])


class World:
    """Simulates moves for one scene. Reuses two contact-detecting spaces (gripper
    empty / holding) and builds a fresh resolving space whenever a contact occurs;
    ``full_runs`` counts the resolving runs."""

    def __init__(self, scene: SceneConfig) -> None:
        self.scene = scene
        self._fast = {False: _Rig(scene, holding=False, resolve=False), True: _Rig(scene, holding=True, resolve=False)}
        b = scene.bin
        self.bin_home = (b.x, b.y, 0.0)
        self.full_runs = 0

    def move(
        self,
        start: Point,
        target: Point,
        engaged: bool,
        hang: float | None,
        object_xy: tuple[float, float] | None,
    ) -> MoveResult:
        """Move the gripper from ``start`` to ``target``.

        ``hang`` is how far below the tip a held object's base hangs (``None`` when
        nothing is held); ``object_xy`` is where the standing object is.
        """
        holding = hang is not None
        length = math.dist(start, target)
        n = max(1, math.ceil(length / self.scene.physics.substep - 1e-9))
        dt = self.scene.physics.substep / self.scene.physics.speed
        keep = _thinned(n)
        surround = (
            not engaged
            and object_xy is not None
            and abs(start[0] - target[0]) < H_EPS
            and abs(start[1] - target[1]) < H_EPS
            and abs(start[0] - object_xy[0]) < H_EPS
            and abs(start[1] - object_xy[1]) < H_EPS
        )
        rig = self._fast[holding]
        rig.place(start, object_xy)
        rig.hang, rig.surround = hang or 0.0, surround
        path = rig.run(start, target, keep, n, dt)
        if path is not None:
            return MoveResult(tuple(path), False, False, object_xy, self.bin_home)
        rig.forget_contacts(dt)
        self.full_runs += 1
        full = _Rig(self.scene, holding, resolve=True)
        full.place(start, object_xy)
        full.hang, full.surround = hang or 0.0, surround
        path = full.run(start, target, keep, n, dt)
        assert path is not None
        full.settle(dt)
        obj = None
        if full.object is not None:
            p = full.object.position
            obj = (p.x / MM, p.y / MM)
        return MoveResult(tuple(path), full.knocked, full.bin_hit, obj, full.bin_pose())


def fits_in_opening(scene: SceneConfig, x: float, y: float) -> bool:
    """A dropped object whose whole footprint is inside the bin's opening lands in it."""
    b, r = scene.bin, scene.object.radius
    return abs(x - b.x) + r <= b.half_width - b.wall + H_EPS and abs(y - b.y) + r <= b.half_depth - b.wall + H_EPS


def touches_bin(scene: SceneConfig, x: float, y: float) -> bool:
    """Does a dropped object's footprint overlap the bin's outer outline?"""
    b, r = scene.bin, scene.object.radius
    dx = max(abs(x - b.x) - b.half_width, 0.0)
    dy = max(abs(y - b.y) - b.half_depth, 0.0)
    return math.hypot(dx, dy) < r - H_EPS
