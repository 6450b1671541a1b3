"""The Pymunk world: a top-down plane with discrete heights ("2D plus height").

Units inside Pymunk are millimetres (Pymunk's default slop and tolerances suit
that scale); everything outside this module is in metres.

* The gripper is a kinematic body; the object and the bin are dynamic bodies
  with mass. There is no gravity in the plane; ``damping`` stands in for floor
  friction so pushed bodies come to rest.
* A move is a straight line travelled at constant speed in fixed time steps,
  each at most ``physics.substep`` long, so nothing tunnels through a wall.
* Each shape has a height range. At every substep the moving shapes' collision
  filters admit only the bodies whose height range they overlap during it: a
  move is split at every height where that changes, so no substep straddles one.
* An open gripper descending vertically onto the object's xy closes around it
  (no contact); any other contact at the object's height knocks it over, and
  any contact with the bin displaces it. A contact that begins with a change of
  height (the fingers or the held object coming down onto a body they already
  overlap in the plane) is a *press*: the pressed body is not pushed sideways;
  the object topples where it stands, the bin counts as displaced where it stands.
* Nothing passes below the floor: a held object whose base would go below z = 0
  hits the floor there, is knocked out of the grip and topples where it hit.

Speed without losing exactness: every non-terminal action is contact-free
(a contact always topples the object or displaces the bin). A move is one
straight segment at constant speed, so whether it touches anything is asked of
Pymunk once per height stretch, by a swept query (``Space.segment_query_first``
with the disc's radius and the stretch's filter categories) in a space that is
never stepped: no contact, no stepping at all. At a contact the whole move is
run in a freshly built space, from the same exact start, with contacts resolved
and bodies left to settle, so terminal outcomes never depend on earlier
episodes. The queries find every contact the former stepped detection found (a
test checks it), and that detection still runs where the resolving runs need
its verdict (``World.move``), so every transition is the one it gave.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Callable

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.interface import MAX_PATH_POINTS
from uarm_tui.sim.layouts import XY, fits_in_opening, touches_bin

__all__ = ["World", "MoveResult", "fits_in_opening", "touches_bin", "height_windows", "move_schedule"]

# Chipmunk's own calls (pymunk 7's cffi module): pymunk's wrappers add microseconds
# of bookkeeping per call (for adding and removing bodies during a step, which this
# module never does).
from pymunk._chipmunk import ffi as _ffi  # noqa: E402
from pymunk._chipmunk import lib as _cp  # noqa: E402

_RAW_STEP = _cp.cpSpaceStep
_RAW_VELOCITY = _cp.cpBodyGetVelocity
_RAW_SPIN = _cp.cpBodyGetAngularVelocity
WILDCARD = int(_ffi.cast("uintptr_t", ~0))  # CP_WILDCARD_COLLISION_TYPE, as pymunk's on_collision(None, None)
ALL_BITS = 0xFFFFFFFF  # a ShapeFilter's default categories and mask


@_ffi.callback("cpCollisionBeginFunc")
def _BEGIN(arbiter: Any, space: Any, data: Any) -> None:
    """The begin handler of every rig: its ``userData`` is the rig."""
    _ffi.from_handle(data)._touch(arbiter)


MM = 1000.0
GRIPPER, OBJECT, HELD_OBJECT, BIN = 1, 2, 3, 4  # collision types
CAT = {GRIPPER: 1, OBJECT: 2, HELD_OBJECT: 4, BIN: 8}  # filter category bits
Point = tuple[float, float, float]
H_EPS = 1e-9  # m: heights closer than this are equal (resting on a rim is no contact)
SNAP = 1e-7  # m of travel: a height crossing this close to a substep's end splits no substep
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


def _free(owner: Any, space: str) -> None:
    """Free a Chipmunk space and its shapes and bodies, all at once and in the thread that drops
    ``owner`` (never by the garbage collector of another thread)."""
    try:
        _cp.cpSpaceFree(getattr(owner, space))
        for shape in owner.shapes:
            _cp.cpShapeFree(shape)
        for body in owner.bodies:
            _cp.cpBodyFree(body)
    except (AttributeError, TypeError):  # pragma: no cover - interpreter shutdown
        pass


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
    """One Pymunk space with its bodies and the contact bookkeeping of a move.

    Built and driven through Chipmunk's own calls (pymunk's cffi ``lib``), making
    exactly the calls that pymunk's ``Space``, ``Body``, ``Circle``, ``Segment``,
    ``space.add`` and ``on_collision`` make, in the same order, without their
    Python bookkeeping: a resolving run builds one of these for every contact, and
    through pymunk's wrappers building it cost more than stepping it."""

    def __init__(self, scene: SceneConfig, holding: bool, resolve: bool, bin_xy: XY | None = None) -> None:
        self.scene = scene
        self.resolve = resolve
        self.space = space = _cp.cpSpaceNew()
        _cp.cpSpaceSetDamping(space, scene.physics.damping)
        g, o, b = scene.gripper, scene.object, scene.bin
        self.gripper = _cp.cpBodyNewKinematic()
        self.finger = finger = _cp.cpCircleShapeNew(self.gripper, g.radius * MM, (0.0, 0.0))
        _cp.cpShapeSetCollisionType(finger, GRIPPER)
        _cp.cpSpaceAddBody(space, self.gripper)
        _cp.cpSpaceAddShape(space, finger)
        self.object: Any = None
        self.held: Any = None
        self.bodies = [self.gripper]
        self.shapes = [finger]
        if holding:
            self.held = held = _cp.cpCircleShapeNew(self.gripper, o.radius * MM, (0.0, 0.0))
            _cp.cpShapeSetCollisionType(held, HELD_OBJECT)
            _cp.cpSpaceAddShape(space, held)
            self.shapes.append(held)
        else:
            self.object = _cp.cpBodyNew(o.mass, _cp.cpMomentForCircle(o.mass, 0.0, o.radius * MM, (0.0, 0.0)))
            shape = _cp.cpCircleShapeNew(self.object, o.radius * MM, (0.0, 0.0))
            _cp.cpShapeSetCollisionType(shape, OBJECT)
            _cp.cpShapeSetFilter(shape, (0, CAT[OBJECT], ALL_BITS))
            _cp.cpShapeSetFriction(shape, 0.5)
            _cp.cpSpaceAddBody(space, self.object)
            _cp.cpSpaceAddShape(space, shape)
            self.bodies.append(self.object)
            self.shapes.append(shape)
        hx, hy = (b.half_width - b.wall / 2) * MM, (b.half_depth - b.wall / 2) * MM
        self.bin = _cp.cpBodyNew(b.mass, _cp.cpMomentForBox(b.mass, 2 * hx, 2 * hy))
        self.bin_xy = (b.x, b.y) if bin_xy is None else bin_xy
        _cp.cpBodySetPosition(self.bin, (self.bin_xy[0] * MM, self.bin_xy[1] * MM))
        self.corners = corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        self.wall_r = b.wall / 2 * MM
        self.finger_r, self.object_r = g.radius * MM, o.radius * MM
        walls = [_cp.cpSegmentShapeNew(self.bin, corners[i], corners[(i + 1) % 4], self.wall_r) for i in range(4)]
        for w in walls:
            _cp.cpShapeSetCollisionType(w, BIN)
            _cp.cpShapeSetFilter(w, (0, CAT[BIN], ALL_BITS))
            _cp.cpShapeSetFriction(w, 0.5)
        _cp.cpSpaceAddBody(space, self.bin)
        for w in walls:
            _cp.cpSpaceAddShape(space, w)
        self.walls = walls
        self.bodies.append(self.bin)
        self.shapes += walls
        self.removed: set[Any] = set()  # bodies taken out of the space (pressed)
        # per-move state (hang and surround shape the height filters; the rest is
        # written by the contact handler)
        self.hang = 0.0
        self.surround = False
        self.contact = False
        self.knocked = False
        self.bin_hit = False
        self.floor_xy: XY | None = None  # where a held object hit the floor
        self.frac = 0.0  # the end of the substep being stepped, as a fraction of the move
        self.first: float | None = None  # where along the move the first contact began
        # the height filters admit only pairs whose height ranges overlap, so the
        # first touch of an admitted pair is a contact. One handler for every pair
        # (registering one costs a fraction of four): the possible pairs are
        # fingers-object, fingers-bin, held object-bin and object-bin.
        handler = _cp.cpSpaceAddCollisionHandler(space, WILDCARD, WILDCARD)
        # cpArbiterGetShapes' out-parameters, the rig's own: Chipmunk calls release the GIL,
        # so a buffer shared by every rig could be overwritten by another thread's step
        self._shape_out = (_ffi.new("cpShape **"), _ffi.new("cpShape **"))
        self._handle = _ffi.new_handle(self)
        handler.userData = self._handle
        handler.beginFunc = _BEGIN

    def __del__(self) -> None:
        _free(self, "space")

    def _touch(self, arbiter: Any) -> None:
        """A standing object in a contact is knocked over; a bin in one is displaced."""
        self.contact = True
        if self.first is None:
            self.first = self.frac
        if self.resolve:
            a, b = self._shape_out
            _cp.cpArbiterGetShapes(arbiter, a, b)
            kinds = (_cp.cpShapeGetCollisionType(a[0]), _cp.cpShapeGetCollisionType(b[0]))
            self.knocked |= OBJECT in kinds
            self.bin_hit |= BIN in kinds
        _cp.cpArbiterSetProcessCollision(arbiter, self.resolve)

    # --- running a move -----------------------------------------------------------
    def position(self, body: Any) -> tuple[float, float]:
        p = _cp.cpBodyGetPosition(body)
        return p.x, p.y

    def place(self, start: Point, object_xy: tuple[float, float] | None, bin_xy: XY | None = None) -> None:
        _cp.cpBodySetPosition(self.gripper, (start[0] * MM, start[1] * MM))
        _cp.cpBodySetVelocity(self.gripper, (0.0, 0.0))
        if self.object is not None and object_xy is not None:
            _cp.cpBodySetPosition(self.object, (object_xy[0] * MM, object_xy[1] * MM))
        if bin_xy is not None and bin_xy != self.bin_xy:  # the layout's bin (at rest, unturned)
            self.bin_xy = bin_xy
            _cp.cpBodySetPosition(self.bin, (bin_xy[0] * MM, bin_xy[1] * MM))
        self.contact = self.knocked = self.bin_hit = False
        self.floor_xy = None
        self.first = None

    def _mask_at(self, z: float, w: tuple[tuple[float, float], ...]) -> tuple[int, int]:
        finger = (CAT[BIN] if w[0][0] < z < w[0][1] else 0) | (
            CAT[OBJECT] if not self.surround and w[1][0] < z < w[1][1] else 0
        )
        held = CAT[BIN] if self.held is not None and w[2][0] < z < w[2][1] else 0
        return finger, held

    def _set_masks(self, masks: tuple[int, int]) -> None:
        _cp.cpShapeSetFilter(self.finger, (0, CAT[GRIPPER], masks[0]))
        if self.held is not None:
            _cp.cpShapeSetFilter(self.held, (0, CAT[HELD_OBJECT], masks[1]))

    def run(
        self, start: Point, target: Point, keep: frozenset[int], n: int, dt: float, split: bool = True
    ) -> list[Point] | None:
        """Step the move; ``None`` if a contact needs resolving (fast rig only).

        Height ranges act as a broad phase: a shape's filter admits only the bodies
        whose height range it overlaps during that substep. The tip height changes
        monotonically along a move, so when no window boundary (and, holding, not
        the floor) lies between its two ends the filters never change; otherwise
        the move is split at every crossing (:func:`move_schedule`), or, with
        ``split=False`` (a resolving run's first try, see ``World.move``), stepped
        in ``n`` equal substeps with each one's filters taken at its end."""
        sx, sy, sz = start
        tx, ty, tz = target
        _cp.cpBodySetVelocity(self.gripper, ((tx - sx) * MM / (n * dt), (ty - sy) * MM / (n * dt)))
        windows = height_windows(self.scene, self.hang)
        floor = self.held is not None and min(sz, tz) < self.hang - H_EPS
        if (floor or filters_vary(sz, tz, windows)) and not split:
            path = self._run_equal(start, target, keep, n, dt, windows)
        elif floor or filters_vary(sz, tz, windows):
            path = self._run_split(start, target, keep, n, dt, windows)
        else:
            path = self._run_level(start, target, keep, n, dt, self._mask_at(sz, windows))
        if path is None:
            return None
        _cp.cpBodySetVelocity(self.gripper, (0.0, 0.0))
        _cp.cpBodySetPosition(self.gripper, (tx * MM, ty * MM))
        if not self.resolve:  # the kinematic body's positions, without a round trip through pymunk
            return straight_path(start, target, keep, n)
        path[-1] = target
        return path

    def _run_level(
        self, start: Point, target: Point, keep: frozenset[int], n: int, dt: float, masks: tuple[int, int]
    ) -> list[Point] | None:
        """A move whose filters never change: ``n`` equal substeps."""
        self._set_masks(masks)
        sz, dz = start[2], target[2] - start[2]
        path: list[Point] = [start]
        step, handle, resolve = _RAW_STEP, self.space, self.resolve
        for k in range(1, n + 1):
            self.frac = k / n
            step(handle, dt)
            if not resolve and self.contact:
                return None
            if resolve and k in keep:
                p = _cp.cpBodyGetPosition(self.gripper)
                path.append((p.x / MM, p.y / MM, sz + dz * k / n))
        return path

    def _run_equal(
        self, start: Point, target: Point, keep: frozenset[int], n: int, dt: float, windows: tuple[Window, ...]
    ) -> list[Point]:
        """A resolving run in ``n`` equal substeps, each with the filters of its end
        height (the stepping every outcome of the default scene was made with);
        presses only on vertical moves."""
        sz, dz = start[2], target[2] - start[2]
        vertical = abs(start[0] - target[0]) < H_EPS and abs(start[1] - target[1]) < H_EPS
        path: list[Point] = [start]
        step, handle = _RAW_STEP, self.space
        current: tuple[int, int] | None = None
        for k in range(1, n + 1):
            z = sz + dz * k / n
            if self.held is not None and z < self.hang - H_EPS:
                self._hit_floor((k - 1) / n)
            masks = self._mask_at(z, windows)
            if masks != current:
                new = masks if current is None else (masks[0] & ~current[0], masks[1] & ~current[1])
                self._set_masks(masks)
                current = masks
                if vertical and (new[0] or new[1]):
                    self._press(new, True, (k - 1) / n)
            self.frac = k / n
            step(handle, dt)
            if k in keep:
                p = _cp.cpBodyGetPosition(self.gripper)
                path.append((p.x / MM, p.y / MM, z))
        return path

    def _run_split(
        self, start: Point, target: Point, keep: frozenset[int], n: int, dt: float, windows: tuple[Window, ...]
    ) -> list[Point] | None:
        """A move that crosses heights: substeps split at every crossing, each with
        the filters of its own height interval; where a filter starts admitting a
        body already overlapped in the plane, that is a press (or, in the fast rig,
        a contact to resolve)."""
        sz, dz = start[2], target[2] - start[2]
        cuts = tuple(c for w in windows for c in w)
        if self.held is not None:
            cuts += (self.hang,)
        schedule = move_schedule(sz, target[2], n, math.dist(start, target), cuts)
        path: list[Point] = [start]
        step, handle, resolve = _RAW_STEP, self.space, self.resolve
        current: tuple[int, int] | None = None
        for f0, f1, k in schedule:
            z_mid = sz + dz * (f0 + f1) / 2
            if self.held is not None and z_mid < self.hang - H_EPS:  # the held base would go below the floor
                if not resolve:
                    self.first = f0
                    return None
                self._hit_floor(f0)
            masks = self._mask_at(z_mid, windows)
            if masks != current:
                new = masks if current is None else (masks[0] & ~current[0], masks[1] & ~current[1])
                self._set_masks(masks)
                current = masks
                if (new[0] or new[1]) and self._press(new, resolve, f0) and not resolve:
                    return None
            self.frac = f1
            step(handle, dt if k and f0 == (k - 1) / n else (f1 - f0) * n * dt)
            if not resolve and self.contact:
                return None
            if resolve and k in keep:
                p = _cp.cpBodyGetPosition(self.gripper)
                path.append((p.x / MM, p.y / MM, sz + dz * k / n))
        return path

    def _press(self, new: tuple[int, int], resolve: bool, at: float) -> bool:
        """Bodies the moving shapes overlap in the plane the moment their filters
        start admitting them (``new``: the categories just admitted, for the fingers
        and the held object): pressed from above or below, not pushed. A pressed
        object topples where it stands and a pressed bin is displaced where it
        stands (both leave the space, so nothing pushes them afterwards)."""
        pressed: list[Any] = []
        for radius, bits in ((self.finger_r, new[0]), (None if self.held is None else self.object_r, new[1])):
            if radius is not None and bits:
                pressed += [b for b in self._overlapped(radius, bits) if b not in pressed]
        if pressed and self.first is None:
            self.first = at
        if not pressed or not resolve:
            return bool(pressed)
        for body in pressed:
            self.knocked |= body == self.object
            self.bin_hit |= body == self.bin
            self.removed.add(body)
            _cp.cpSpaceRemoveBody(self.space, body)
            for shape in self.shapes:
                if _cp.cpShapeGetBody(shape) == body:
                    _cp.cpSpaceRemoveShape(self.space, shape)
        return True

    def _overlapped(self, r: float, bits: int) -> list[Any]:
        """The bodies of categories ``bits`` that a disc of radius ``r`` on the gripper
        overlaps in the plane now, by Chipmunk's own circle-circle and
        circle-segment tests on the bodies' current transforms. (Pymunk's
        ``shape_query`` tests against the other shapes' cached geometry, which
        only a step updates: at the start of a move the standing object, just
        placed, was still where the space was built, so a press on a move's
        first substep, from the object's top, was missed and then resolved as
        a sideways shove.)"""
        cx, cy = self.position(self.gripper)
        out = []
        obj = self.object
        if bits & CAT[OBJECT] and obj is not None and obj not in self.removed:
            (ox, oy), d = self.position(obj), r + self.object_r
            if (ox - cx) ** 2 + (oy - cy) ** 2 < d * d:
                out.append(obj)
        if bits & CAT[BIN] and self.bin not in self.removed:
            corners, to_world = self.corners, _cp.cpBodyLocalToWorld
            for i in range(4):
                a = to_world(self.bin, corners[i])
                b = to_world(self.bin, corners[(i + 1) % 4])
                ax, ay, dx, dy = a.x, a.y, b.x - a.x, b.y - a.y
                t = min(max((dx * (cx - ax) + dy * (cy - ay)) / (dx * dx + dy * dy), 0.0), 1.0)
                px, py, d = ax + dx * t - cx, ay + dy * t - cy, r + self.wall_r
                if px * px + py * py < d * d:
                    out.append(self.bin)
                    break
        return out

    def _hit_floor(self, at: float) -> None:
        """The held object's base reaches z = 0: it is knocked out of the grip and
        topples there (once per move)."""
        if self.held is None or self.floor_xy is not None:
            return
        if self.first is None:
            self.first = at
        x, y = self.position(self.gripper)
        self.floor_xy = (x / MM, y / MM)
        self.knocked = True
        _cp.cpSpaceRemoveShape(self.space, self.held)
        self.held = None

    def forget_contacts(self, dt: float) -> None:
        """After an aborted move, part the shapes and step until Chipmunk drops the
        ignored contact from its cache, so it cannot hide a contact in a later move."""
        _cp.cpBodySetVelocity(self.gripper, (0.0, 0.0))
        _cp.cpBodySetPosition(self.gripper, (1e9, 1e9))
        step, handle = _RAW_STEP, self.space
        for _ in range(_cp.cpSpaceGetCollisionPersistence(self.space) + 2):
            step(handle, dt)

    def settle(self, dt: float) -> None:
        """Let pushed bodies slide to rest (floor friction is the space's damping);
        rest is checked every 4 steps."""
        rest = self.scene.physics.rest_speed * MM
        bodies = [b for b in (self.object, self.bin) if b is not None]
        at_rest = _at_rest_check(bodies, rest)
        step, handle = _RAW_STEP, self.space
        for i in range(self.scene.physics.settle_steps):
            if i % 4 == 0 and at_rest():
                break
            step(handle, dt)

    def bin_pose(self) -> tuple[float, float, float]:
        x, y = self.position(self.bin)
        return (x / MM, y / MM, _cp.cpBodyGetAngle(self.bin))

    def object_xy(self) -> XY:
        x, y = self.position(self.object)
        return (x / MM, y / MM)


def _at_rest_check(handles: list[Any], rest: float) -> Callable[[], bool]:
    """``at_rest()``: every body slower than ``rest`` and turning slower than 1e-4 rad/s.
    The speed is computed exactly as pymunk's ``Vec2d.length`` does."""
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
    for k in _sorted(keep):
        f = k / n
        path.append((sx + (tx - sx) * f, sy + (ty - sy) * f, sz + dz * k / n))
    path[-1] = target
    return path


@functools.lru_cache(maxsize=None)
def _sorted(keep: frozenset[int]) -> tuple[int, ...]:
    return tuple(sorted(keep))


@functools.lru_cache(maxsize=None)
def _thinned(n: int) -> frozenset[int]:
    """Substep indices to record: at most MAX_PATH_POINTS - 1 of them, always the last."""
    stride = max(1, math.ceil(n / (MAX_PATH_POINTS - 1)))
    return frozenset(list(range(stride, n, stride)) + [n])


QUERY_SLACK = 1e-4  # mm added to a swept query's radius: Chipmunk sees contacts at 4e-7 mm of clearance


class _Probe:
    """A Pymunk space that is only ever queried, never stepped: the standing object
    and the bin's walls, each shape in its filter category. A move is one straight
    segment at constant speed; between two heights at which a filter changes (a
    *stretch*) the fingers, and a held object, admit a fixed set of categories, so
    one ``segment_query_first`` with the disc's radius per disc and stretch finds
    the first contact along it (Chipmunk counts a segment that starts inside a
    shape as a hit at its start, so presses are found too)."""

    def __init__(self, scene: SceneConfig) -> None:
        self.scene = scene
        # Chipmunk's own calls, as pymunk's Space, Body, Circle, Segment and add make
        # them, freed together by __del__: pymunk's wrappers are reference cycles
        # (each holds a handle to itself) freed one by one by whichever thread's
        # garbage collector finds them, which aborted Chipmunk when it freed a
        # body while another thread freed its space (see _Rig.__del__)
        self._space = space = _cp.cpSpaceNew()
        g, o, b = scene.gripper, scene.object, scene.bin
        self.finger_r = g.radius * MM + QUERY_SLACK
        self.held_r = o.radius * MM + QUERY_SLACK
        self.object = _cp.cpBodyNewKinematic()
        shape = _cp.cpCircleShapeNew(self.object, o.radius * MM, (0.0, 0.0))
        _cp.cpShapeSetFilter(shape, (0, CAT[OBJECT], ALL_BITS))
        hx, hy = (b.half_width - b.wall / 2) * MM, (b.half_depth - b.wall / 2) * MM
        self.bin = _cp.cpBodyNewKinematic()
        corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        walls = [_cp.cpSegmentShapeNew(self.bin, corners[i], corners[(i + 1) % 4], b.wall / 2 * MM) for i in range(4)]
        for w in walls:
            _cp.cpShapeSetFilter(w, (0, CAT[BIN], ALL_BITS))
        _cp.cpSpaceAddBody(space, self.object)
        _cp.cpSpaceAddShape(space, shape)
        _cp.cpSpaceAddBody(space, self.bin)
        for w in walls:
            _cp.cpSpaceAddShape(space, w)
        self.bodies = [self.object, self.bin]
        self.shapes = [shape, *walls]
        self.at: tuple[XY | None, XY | None] = (None, None)
        self._hit = _ffi.new("cpSegmentQueryInfo *")
        self._heights: dict[float | None, tuple[tuple[Window, Window, Window], tuple[float, ...]]] = {}

    def __del__(self) -> None:
        _free(self, "_space")

    def place(self, object_xy: XY | None, bin_xy: XY) -> None:
        if object_xy != self.at[0] and object_xy is not None:
            _cp.cpBodySetPosition(self.object, (object_xy[0] * MM, object_xy[1] * MM))
            _cp.cpSpaceReindexShapesForBody(self._space, self.object)
        if bin_xy != self.at[1]:
            _cp.cpBodySetPosition(self.bin, (bin_xy[0] * MM, bin_xy[1] * MM))
            _cp.cpSpaceReindexShapesForBody(self._space, self.bin)
        self.at = (object_xy, bin_xy)

    def _windows(self, hang: float | None) -> tuple[tuple[Window, Window, Window], tuple[float, ...]]:
        """The height windows for ``hang`` and the tip heights where a filter changes."""
        got = self._heights.get(hang)
        if got is None:
            windows = height_windows(self.scene, hang or 0.0)
            cuts = tuple(c for w in windows for c in w) + (() if hang is None else (hang,))
            got = self._heights[hang] = (windows, cuts)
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
        query, space, hit = _cp.cpSpaceSegmentQueryFirst, self._space, self._hit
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
                if bits and query(space, pa, pb, radius, (0, ALL_BITS, bits), hit) != _ffi.NULL:
                    f = a + (b - a) * hit.alpha
                    first = f if first is None else min(first, f)
        return first


class World:
    """Simulates moves for one scene. Contacts are detected by swept queries
    (:class:`_Probe`; ``detect="stepped"``: by stepping a reusable contact-detecting
    space, gripper empty / holding, every substep, as before); a fresh resolving
    space is built whenever a contact occurs. ``full_runs`` counts the resolving
    runs, ``stepped_checks`` the moves the stepped detection ran for (the
    ``detect="swept"`` fallback, see :meth:`move`)."""

    def __init__(self, scene: SceneConfig, detect: str = "swept") -> None:
        if detect not in ("swept", "stepped"):
            raise ValueError(f"detect must be 'swept' or 'stepped', got {detect!r}")
        self.scene = scene
        self.detect = detect
        self._fast = {False: _Rig(scene, holding=False, resolve=False), True: _Rig(scene, holding=True, resolve=False)}
        self._probe = _Probe(scene)
        b = scene.bin
        self.bin_home = (b.x, b.y, 0.0)
        self.full_runs = 0
        self.stepped_checks = 0

    def touches(self, start: Point, target: Point, engaged: bool, hang: float | None, object_xy: XY | None,
                bin_xy: XY | None = None) -> bool:
        """Whether the swept queries find a contact on this move (a superset of the
        contacts the stepped detection sees; the tests check both against
        independent geometry). The arguments are ``move``'s."""
        bin_xy = (self.scene.bin.x, self.scene.bin.y) if bin_xy is None else bin_xy
        return self._swept(start, target, hang, object_xy, bin_xy, _surrounds(start, target, engaged, object_xy)) is not None

    def _swept(self, start: Point, target: Point, hang: float | None, object_xy: XY | None, bin_xy: XY,
               surround: bool) -> float | None:
        """The swept queries' bound on the first contact (``None``: no contact)."""
        self._probe.place(object_xy, bin_xy)
        return self._probe.first_contact(start, target, hang, object_xy is not None, surround)

    def _stepped_first(
        self, start: Point, target: Point, holding: bool, hang: float | None, surround: bool,
        object_xy: tuple[float, float] | None, bin_xy: XY, keep: frozenset[int], n: int, dt: float,
    ) -> float | None:
        """The stepped detection: where along the move it first saw a contact
        (``None``: the move is contact-free)."""
        self.stepped_checks += 1
        rig = self._fast[holding]
        rig.place(start, object_xy, bin_xy)
        rig.hang, rig.surround = hang or 0.0, surround
        if rig.run(start, target, keep, n, dt) is not None:
            return None
        rig.forget_contacts(dt)
        return rig.first

    def move(
        self,
        start: Point,
        target: Point,
        engaged: bool,
        hang: float | None,
        object_xy: tuple[float, float] | None,
        bin_xy: XY | None = None,
        resolve: bool = True,
    ) -> MoveResult | None:
        """Move the gripper from ``start`` to ``target``.

        ``hang`` is how far below the tip a held object's base hangs (``None`` when
        nothing is held); ``object_xy`` is where the standing object is; ``bin_xy``
        where the bin stands (the layout's; by default the configured centre).
        ``resolve=False`` returns ``None`` at a contact instead of resolving it.
        """
        holding = hang is not None
        bin_xy = (self.scene.bin.x, self.scene.bin.y) if bin_xy is None else bin_xy
        length = math.dist(start, target)
        n = max(1, math.ceil(length / self.scene.physics.substep - 1e-9))
        dt = self.scene.physics.substep / self.scene.physics.speed
        keep = _thinned(n)
        surround = _surrounds(start, target, engaged, object_xy)

        def free() -> MoveResult:
            path = straight_path(start, target, keep, n)
            return MoveResult(tuple(path), False, False, object_xy, (bin_xy[0], bin_xy[1], 0.0))

        def stepped() -> float | None:
            """The stepped detection's first contact (``None``: contact-free)."""
            return self._stepped_first(start, target, holding, hang, surround, object_xy, bin_xy, keep, n, dt)

        detected: float | None = None
        known = self.detect == "stepped"  # whether ``detected`` is the stepped detection's
        if known:
            bound = detected = stepped()
        else:
            # The swept queries find every contact the stepped detection would
            # (and, rarely, a graze of under MISSABLE_DEPTH that it steps over):
            # no contact, no physics. A contact is confirmed below by the
            # resolving runs, or by the stepped detection where they cannot tell.
            bound = self._swept(start, target, hang, object_xy, bin_xy, surround)
            if bound is not None and not resolve:
                bound = detected = stepped()
                known = True
        if bound is None:
            return free()
        if not resolve:
            return None
        # Resolve the contact in a fresh space: first in equal substeps (the stepping
        # the default scene's outcomes were made with), and again split at every
        # height crossing if that run saw its first contact more than a substep
        # after the stepped detection did (a contact equal substeps step over). The
        # swept bound is at or before that detection, so a first contact within a
        # substep of the bound needs no stepped detection; a later one asks it.
        # The split run steps exactly as the stepped detection does: when it sees
        # no contact, neither does that detection, and the move is contact-free.
        self.full_runs += 1
        for split in (False, True):
            full = _Rig(self.scene, holding, resolve=True, bin_xy=bin_xy)
            full.place(start, object_xy)
            full.hang, full.surround = hang or 0.0, surround
            path = full.run(start, target, keep, n, dt, split=split)
            assert path is not None
            if split or full.first is None:
                continue
            if not known and full.first <= bound + 1 / n + 1e-12:
                break
            if not known:
                detected, known = stepped(), True
            if detected is not None and full.first <= detected + 1 / n + 1e-12:
                break
        if full.first is None:
            return free()
        full.settle(dt)
        obj = full.floor_xy
        if full.object is not None:
            obj = full.object_xy()
        return MoveResult(tuple(path), full.knocked, full.bin_hit, obj, full.bin_pose())


def _surrounds(start: Point, target: Point, engaged: bool, object_xy: tuple[float, float] | None) -> bool:
    """An open gripper moving vertically at the object's xy surrounds it."""
    return (
        not engaged
        and object_xy is not None
        and abs(start[0] - target[0]) < H_EPS
        and abs(start[1] - target[1]) < H_EPS
        and abs(start[0] - object_xy[0]) < H_EPS
        and abs(start[1] - object_xy[1]) < H_EPS
    )
