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
from uarm_tui.sim.interface import MAX_PATH_POINTS
from uarm_tui.sim.layouts import XY, fits_in_opening, touches_bin

__all__ = ["World", "MoveResult", "fits_in_opening", "touches_bin", "height_windows", "move_schedule"]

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

    def __init__(self, scene: SceneConfig, holding: bool, resolve: bool, bin_xy: XY | None = None) -> None:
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
        self.bin_xy = (b.x, b.y) if bin_xy is None else bin_xy
        self.bin.position = (self.bin_xy[0] * MM, self.bin_xy[1] * MM)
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
        self.floor_xy: XY | None = None  # where a held object hit the floor
        self.frac = 0.0  # the end of the substep being stepped, as a fraction of the move
        self.first: float | None = None  # where along the move the first contact began
        # the height filters admit only pairs whose height ranges overlap, so the
        # first touch of an admitted pair is a contact. One handler for every pair
        # (registering one costs a fraction of four): the possible pairs are
        # fingers-object, fingers-bin, held object-bin and object-bin.
        space.on_collision(None, None, begin=self._touch)

    def _touch(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        """A standing object in a contact is knocked over; a bin in one is displaced."""
        self.contact = True
        if self.first is None:
            self.first = self.frac
        if self.resolve:
            a, b = arbiter.shapes
            kinds = (a.collision_type, b.collision_type)
            self.knocked |= OBJECT in kinds
            self.bin_hit |= BIN in kinds
        arbiter.process_collision = self.resolve

    # --- running a move -----------------------------------------------------------
    def place(self, start: Point, object_xy: tuple[float, float] | None, bin_xy: XY | None = None) -> None:
        self.gripper.position = (start[0] * MM, start[1] * MM)
        self.gripper.velocity = (0.0, 0.0)
        if self.object is not None and object_xy is not None:
            self.object.position = (object_xy[0] * MM, object_xy[1] * MM)
        if bin_xy is not None and bin_xy != self.bin_xy:  # the layout's bin (at rest, unturned)
            self.bin_xy = bin_xy
            self.bin.position = (bin_xy[0] * MM, bin_xy[1] * MM)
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
        self.finger.filter = pymunk.ShapeFilter(categories=CAT[GRIPPER], mask=masks[0])
        if self.held is not None:
            self.held.filter = pymunk.ShapeFilter(categories=CAT[HELD_OBJECT], mask=masks[1])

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
        self.gripper.velocity = ((tx - sx) * MM / (n * dt), (ty - sy) * MM / (n * dt))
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
        self.gripper.velocity = (0.0, 0.0)
        self.gripper.position = (tx * MM, ty * MM)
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
        step, handle, resolve = _stepper(self.space), self.space._space, self.resolve
        for k in range(1, n + 1):
            self.frac = k / n
            step(handle, dt)
            if not resolve and self.contact:
                return None
            if resolve and k in keep:
                p = self.gripper.position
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
        step, handle = _stepper(self.space), self.space._space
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
                p = self.gripper.position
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
        step, handle, resolve = _stepper(self.space), self.space._space, self.resolve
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
                p = self.gripper.position
                path.append((p.x / MM, p.y / MM, sz + dz * k / n))
        return path

    def _press(self, new: tuple[int, int], resolve: bool, at: float) -> bool:
        """Bodies the moving shapes overlap in the plane the moment their filters
        start admitting them (``new``: the categories just admitted, for the fingers
        and the held object): pressed from above or below, not pushed. A pressed
        object topples where it stands and a pressed bin is displaced where it
        stands (both leave the space, so nothing pushes them afterwards)."""
        pressed = set()
        for shape, bits in ((self.finger, new[0]), (self.held, new[1])):
            if shape is None or not bits:
                continue
            for q in self.space.shape_query(shape):
                if q.shape is not None and q.shape.filter.categories & bits:
                    pressed.add(q.shape.body)
        if pressed and self.first is None:
            self.first = at
        if not pressed or not resolve:
            return bool(pressed)
        for body in pressed:
            self.knocked |= body is self.object
            self.bin_hit |= body is self.bin
            self.space.remove(body, *body.shapes)
        return True

    def _hit_floor(self, at: float) -> None:
        """The held object's base reaches z = 0: it is knocked out of the grip and
        topples there (once per move)."""
        if self.held is None or self.floor_xy is not None:
            return
        if self.first is None:
            self.first = at
        p = self.gripper.position
        self.floor_xy = (p.x / MM, p.y / MM)
        self.knocked = True
        self.space.remove(self.held)
        self.held = None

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
        surround = (
            not engaged
            and object_xy is not None
            and abs(start[0] - target[0]) < H_EPS
            and abs(start[1] - target[1]) < H_EPS
            and abs(start[0] - object_xy[0]) < H_EPS
            and abs(start[1] - object_xy[1]) < H_EPS
        )
        rig = self._fast[holding]
        rig.place(start, object_xy, bin_xy)
        rig.hang, rig.surround = hang or 0.0, surround
        path = rig.run(start, target, keep, n, dt)
        if path is not None:
            return MoveResult(tuple(path), False, False, object_xy, (bin_xy[0], bin_xy[1], 0.0))
        detected = rig.first
        rig.forget_contacts(dt)
        if not resolve:
            return None
        # Resolve the contact in a fresh space: first in equal substeps (the stepping
        # the default scene's outcomes were made with), and again split at every
        # height crossing if that run saw its first contact more than a substep
        # after the detecting pass did (a contact equal substeps step over).
        self.full_runs += 1
        for split in (False, True):
            full = _Rig(self.scene, holding, resolve=True, bin_xy=bin_xy)
            full.place(start, object_xy)
            full.hang, full.surround = hang or 0.0, surround
            path = full.run(start, target, keep, n, dt, split=split)
            assert path is not None
            if full.first is not None and detected is not None and full.first <= detected + 1 / n + 1e-12:
                break
        full.settle(dt)
        obj = full.floor_xy
        if full.object is not None:
            p = full.object.position
            obj = (p.x / MM, p.y / MM)
        return MoveResult(tuple(path), full.knocked, full.bin_hit, obj, full.bin_pose())
