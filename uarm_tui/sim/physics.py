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
(a contact always topples the object or displaces the bin), so moves first run
in a reusable space in which contacts are detected but not resolved. The first
time a contact would be resolved, the whole move is run again in a freshly
built space, from the same exact start, with contacts resolved and bodies left
to settle. Terminal outcomes therefore never depend on earlier episodes.
"""

from __future__ import annotations

import dataclasses
import math

import pymunk

from uarm_tui.sim.config import SceneConfig

try:  # Chipmunk's own step: pymunk's wrapper adds ~2 us of bookkeeping per call for
    # adding/removing bodies during a step, which this module never does.
    from pymunk._chipmunk import lib as _cp

    _RAW_STEP = _cp.cpSpaceStep
except (ImportError, AttributeError):  # pragma: no cover - other pymunk builds
    _RAW_STEP = None

MM = 1000.0
GRIPPER, OBJECT, HELD_OBJECT, BIN = 1, 2, 3, 4  # collision types
CAT = {GRIPPER: 1, OBJECT: 2, HELD_OBJECT: 4, BIN: 8}  # filter category bits
H_EPS = 1e-9
Point = tuple[float, float, float]
MAX_PATH_POINTS = 30


@dataclasses.dataclass(frozen=True)
class MoveResult:
    """What a move did. Positions in metres; ``path`` is the gripper as the physics
    substeps saw it, thinned to at most ``MAX_PATH_POINTS`` points."""

    path: tuple[Point, ...]
    knocked: bool
    bin_hit: bool
    object_xy: tuple[float, float] | None
    bin_pose: tuple[float, float, float]


def overlaps(a0: float, a1: float, b0: float, b1: float) -> bool:
    """Open-interval overlap: resting on a rim or a lid is not contact."""
    return a0 < b1 - H_EPS and b0 < a1 - H_EPS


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
        # per-move state read by the handlers
        self.z = 0.0
        self.hang = 0.0
        self.surround = False
        self.contact = False
        self.knocked = False
        self.bin_hit = False
        # the height filters admit only pairs whose height ranges overlap, so the
        # first touch of an admitted pair is a contact
        space.on_collision(GRIPPER, OBJECT, begin=self._knock)
        space.on_collision(GRIPPER, BIN, begin=self._push_bin)
        space.on_collision(HELD_OBJECT, BIN, begin=self._push_bin)
        space.on_collision(OBJECT, BIN, begin=self._object_bin)

    def _touch(self, arbiter: pymunk.Arbiter, knock: bool, bin_hit: bool) -> None:
        self.contact = True
        if self.resolve:
            self.knocked |= knock
            self.bin_hit |= bin_hit
        arbiter.process_collision = self.resolve

    def _knock(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self._touch(arbiter, knock=True, bin_hit=False)

    def _push_bin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self._touch(arbiter, knock=False, bin_hit=True)

    def _object_bin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self._touch(arbiter, knock=True, bin_hit=True)

    # --- running a move -----------------------------------------------------------
    def place(self, start: Point, object_xy: tuple[float, float] | None) -> None:
        self.gripper.position = (start[0] * MM, start[1] * MM)
        self.gripper.velocity = (0.0, 0.0)
        if self.object is not None and object_xy is not None:
            self.object.position = (object_xy[0] * MM, object_xy[1] * MM)
        self.contact = self.knocked = self.bin_hit = False

    def _windows(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """Open intervals of tip height ``z`` in which the fingers overlap the bin's and
        the object's height ranges, and the held object overlaps the bin's. Overlap is
        open: resting on a rim is no contact."""
        gh, oh, bh, hang = self.scene.gripper.height, self.scene.object.height, self.scene.bin.height, self.hang
        return (H_EPS - gh, bh - H_EPS), (H_EPS - gh, oh - H_EPS), (hang + H_EPS - oh, hang + bh - H_EPS)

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
        self.gripper.velocity = ((tx - sx) * MM / (n * dt), (ty - sy) * MM / (n * dt))
        path: list[Point] = [start]
        handle = self.space._space
        windows = self._windows()
        current = self._mask_at(sz, windows)
        self._set_masks(current)
        # z is monotone along a move, so if no window lies between the two ends
        # (each end inside it or both on the same side) the filters never change
        varies = any((lo < sz < hi) != (lo < tz < hi) or (sz <= lo) != (tz <= lo) for lo, hi in windows)
        for k in range(1, n + 1):
            z = sz + (tz - sz) * k / n
            self.z = z
            if varies:
                masks = self._mask_at(z, windows)
                if masks != current:
                    self._set_masks(masks)
                    current = masks
            _step(self.space, handle, dt)
            if self.contact and not self.resolve:
                return None
            if k in keep:
                if self.resolve:
                    p = self.gripper.position
                    path.append((p.x / MM, p.y / MM, z))
                else:  # the kinematic body's position, without a round trip through pymunk
                    f = k / n
                    path.append((sx + (tx - sx) * f, sy + (ty - sy) * f, z))
        self.gripper.velocity = (0.0, 0.0)
        self.gripper.position = (tx * MM, ty * MM)
        path[-1] = target
        return path

    def forget_contacts(self, dt: float) -> None:
        """After an aborted move, part the shapes and step until Chipmunk drops the
        ignored contact from its cache, so it cannot hide a contact in a later move."""
        self.gripper.velocity = (0.0, 0.0)
        self.gripper.position = (1e9, 1e9)
        for _ in range(self.space.collision_persistence + 2):
            _step(self.space, self.space._space, dt)

    def settle(self, dt: float) -> None:
        """Let pushed bodies slide to rest (floor friction is the space's damping)."""
        rest = self.scene.physics.rest_speed * MM
        bodies = [b for b in (self.object, self.bin) if b is not None]
        for i in range(self.scene.physics.settle_steps):
            if i % 4 == 0 and all(b.velocity.length < rest and abs(b.angular_velocity) < 1e-4 for b in bodies):
                break
            _step(self.space, self.space._space, dt)

    def bin_pose(self) -> tuple[float, float, float]:
        p = self.bin.position
        return (p.x / MM, p.y / MM, self.bin.angle)


def _step(space: pymunk.Space, handle: object, dt: float) -> None:
    if _RAW_STEP is None:
        space.step(dt)
    else:
        _RAW_STEP(handle, dt)


def _thinned(n: int) -> frozenset[int]:
    """Substep indices to record: at most MAX_PATH_POINTS - 1 of them, always the last."""
    stride = max(1, math.ceil(n / (MAX_PATH_POINTS - 1)))
    return frozenset(list(range(stride, n, stride)) + [n])


class World:
    """Simulates moves for one scene. Reuses two contact-detecting spaces (gripper
    empty / holding) and builds a fresh resolving space whenever a contact occurs."""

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
        rig.z, rig.hang, rig.surround = start[2], hang or 0.0, surround
        path = rig.run(start, target, keep, n, dt)
        if path is not None:
            return MoveResult(tuple(path), False, False, object_xy, self.bin_home)
        rig.forget_contacts(dt)
        self.full_runs += 1
        full = _Rig(self.scene, holding, resolve=True)
        full.place(start, object_xy)
        full.z, full.hang, full.surround = start[2], hang or 0.0, surround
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
