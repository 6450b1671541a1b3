"""A stepped Chipmunk space for one move: the bodies, the height filters, contacts and presses.

Contact detection (``resolve=False``) and resolving runs (docs/simulator.md, "Exact and fast")."""

from __future__ import annotations

import math
from typing import Any, Callable

from uarm_tui.sim.bodies import BIN, CAT, GRIPPER, HELD_OBJECT, MM, OBJECT, Bodies, BodyPlan, cp, ffi
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.layouts import XY
from uarm_tui.sim.moves import (
    H_EPS, Point, Substep, Window, filter_cuts, filters_vary, height_windows, straight_path, substeps,
)

__all__ = ["Rig"]

_RAW_STEP = cp.cpSpaceStep
_RAW_VELOCITY = cp.cpBodyGetVelocity
_RAW_SPIN = cp.cpBodyGetAngularVelocity
WILDCARD = int(ffi.cast("uintptr_t", ~0))  # CP_WILDCARD_COLLISION_TYPE, as pymunk's on_collision(None, None)


@ffi.callback("cpCollisionBeginFunc")
def _BEGIN(arbiter: Any, space: Any, data: Any) -> None:
    """The begin handler of every rig: its ``userData`` is the rig."""
    ffi.from_handle(data)._touch(arbiter)


class Rig:
    """One Pymunk space with its bodies and the contact bookkeeping of a move.

    Built and driven through Chipmunk's own calls (:class:`Bodies`): a resolving
    run builds one of these for every contact, and through pymunk's wrappers
    building it cost more than stepping it."""

    def __init__(self, scene: SceneConfig, holding: bool, resolve: bool, bin_xy: XY | None = None,
                 plan: BodyPlan | None = None) -> None:
        self.scene = scene
        self.resolve = resolve
        self.world = world = Bodies(plan or BodyPlan.of(scene), damping=True)
        self.space = space = world.space
        self.plan = world.plan
        self.gripper, self.finger, self.held = world.add_gripper(holding)
        self.object: Any = None if holding else world.add_object(moving=True)
        self.bin_xy = (scene.bin.x, scene.bin.y) if bin_xy is None else bin_xy
        self.bin = world.add_bin(moving=True, xy=self.bin_xy)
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
        handler = cp.cpSpaceAddCollisionHandler(space, WILDCARD, WILDCARD)
        # cpArbiterGetShapes' out-parameters, the rig's own: Chipmunk calls release the GIL,
        # so a buffer shared by every rig could be overwritten by another thread's step
        self._shape_out = (ffi.new("cpShape **"), ffi.new("cpShape **"))
        self._handle = ffi.new_handle(self)
        handler.userData = self._handle
        handler.beginFunc = _BEGIN

    def _touch(self, arbiter: Any) -> None:
        """A standing object in a contact is knocked over; a bin in one is displaced."""
        self.contact = True
        if self.first is None:
            self.first = self.frac
        if self.resolve:
            a, b = self._shape_out
            cp.cpArbiterGetShapes(arbiter, a, b)
            kinds = (cp.cpShapeGetCollisionType(a[0]), cp.cpShapeGetCollisionType(b[0]))
            self.knocked |= OBJECT in kinds
            self.bin_hit |= BIN in kinds
        cp.cpArbiterSetProcessCollision(arbiter, self.resolve)

    # --- running a move -----------------------------------------------------------
    def position(self, body: Any) -> tuple[float, float]:
        p = cp.cpBodyGetPosition(body)
        return p.x, p.y

    def place(self, start: Point, object_xy: tuple[float, float] | None, bin_xy: XY | None = None) -> None:
        cp.cpBodySetPosition(self.gripper, (start[0] * MM, start[1] * MM))
        cp.cpBodySetVelocity(self.gripper, (0.0, 0.0))
        if self.object is not None and object_xy is not None:
            cp.cpBodySetPosition(self.object, (object_xy[0] * MM, object_xy[1] * MM))
        if bin_xy is not None and bin_xy != self.bin_xy:  # the layout's bin (at rest, unturned)
            self.bin_xy = bin_xy
            cp.cpBodySetPosition(self.bin, (bin_xy[0] * MM, bin_xy[1] * MM))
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
        cp.cpShapeSetFilter(self.finger, (0, CAT[GRIPPER], masks[0]))
        if self.held is not None:
            cp.cpShapeSetFilter(self.held, (0, CAT[HELD_OBJECT], masks[1]))

    def run(
        self, start: Point, target: Point, keep: frozenset[int], n: int, dt: float, split: bool = True
    ) -> list[Point] | None:
        """Step the move; ``None`` if a contact needs resolving (fast rig only).

        Height ranges act as a broad phase: a shape's filter admits only the bodies
        whose height range it overlaps during that substep. The tip height changes
        monotonically along a move, so when no window boundary (and, holding, not
        the floor) lies between its two ends the filters never change: ``n`` equal
        substeps, no presses. Otherwise the move is split at every crossing
        (:func:`~uarm_tui.sim.moves.move_schedule`), or, with ``split=False`` (a
        resolving run's first try, see ``World.move``), stepped in ``n`` equal
        substeps with each one's filters taken at its end, presses only on
        vertical moves."""
        sx, sy, sz = start
        tx, ty, tz = target
        cp.cpBodySetVelocity(self.gripper, ((tx - sx) * MM / (n * dt), (ty - sy) * MM / (n * dt)))
        windows = height_windows(self.scene, self.hang)
        floor = self.held is not None and min(sz, tz) < self.hang - H_EPS
        if not (floor or filters_vary(sz, tz, windows)):
            steps, press = substeps(start, target, n, None, at_end=False), False
        elif not split:
            vertical = abs(sx - tx) < H_EPS and abs(sy - ty) < H_EPS
            steps, press = substeps(start, target, n, None, at_end=True), vertical
        else:
            cuts = filter_cuts(windows, self.hang if self.held is not None else None)
            steps, press = substeps(start, target, n, cuts, at_end=False), True
        path = self._step(start, target, keep, n, dt, windows, steps, press)
        if path is None:
            return None
        cp.cpBodySetVelocity(self.gripper, (0.0, 0.0))
        cp.cpBodySetPosition(self.gripper, (tx * MM, ty * MM))
        if not self.resolve:  # the kinematic body's positions, without a round trip through pymunk
            return straight_path(start, target, keep, n)
        path[-1] = target
        return path

    def _step(
        self, start: Point, target: Point, keep: frozenset[int], n: int, dt: float, windows: tuple[Window, ...],
        steps: list[Substep], press: bool,
    ) -> list[Point] | None:
        """The one stepping loop: each substep with the filters of its height, a held
        object's base below the floor knocked out, presses where a filter starts
        admitting a body already overlapped in the plane (``press``), and, in the
        fast rig, ``None`` at the first contact to resolve."""
        sz, dz = start[2], target[2] - start[2]
        path: list[Point] = [start]
        step, handle, resolve = _RAW_STEP, self.space, self.resolve
        current: tuple[int, int] | None = None
        for f0, f1, k, z in steps:
            if self.held is not None and z < self.hang - H_EPS:  # the held base would go below the floor
                if not resolve:
                    self.first = f0
                    return None
                self._hit_floor(f0)
            masks = self._mask_at(z, windows)
            if masks != current:
                new = masks if current is None else (masks[0] & ~current[0], masks[1] & ~current[1])
                self._set_masks(masks)
                current = masks
                if press and (new[0] or new[1]) and self._press(new, resolve, f0) and not resolve:
                    return None
            self.frac = f1
            step(handle, dt if k and f0 == (k - 1) / n else (f1 - f0) * n * dt)
            if not resolve and self.contact:
                return None
            if resolve and k in keep:
                p = cp.cpBodyGetPosition(self.gripper)
                path.append((p.x / MM, p.y / MM, sz + dz * k / n))
        return path

    def _press(self, new: tuple[int, int], resolve: bool, at: float) -> bool:
        """Bodies the moving shapes overlap in the plane the moment their filters
        start admitting them (``new``: the categories just admitted, for the fingers
        and the held object): pressed from above or below, not pushed. A pressed
        object topples where it stands and a pressed bin is displaced where it
        stands (both leave the space, so nothing pushes them afterwards)."""
        pressed: list[Any] = []
        for radius, bits in ((self.plan.finger_r, new[0]), (None if self.held is None else self.plan.object_r, new[1])):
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
            cp.cpSpaceRemoveBody(self.space, body)
            for shape in self.world.shapes:
                if cp.cpShapeGetBody(shape) == body:
                    cp.cpSpaceRemoveShape(self.space, shape)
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
            (ox, oy), d = self.position(obj), r + self.plan.object_r
            if (ox - cx) ** 2 + (oy - cy) ** 2 < d * d:
                out.append(obj)
        if bits & CAT[BIN] and self.bin not in self.removed:
            corners, to_world = self.plan.corners, cp.cpBodyLocalToWorld
            for i in range(4):
                a = to_world(self.bin, corners[i])
                b = to_world(self.bin, corners[(i + 1) % 4])
                ax, ay, dx, dy = a.x, a.y, b.x - a.x, b.y - a.y
                t = min(max((dx * (cx - ax) + dy * (cy - ay)) / (dx * dx + dy * dy), 0.0), 1.0)
                px, py, d = ax + dx * t - cx, ay + dy * t - cy, r + self.plan.wall_r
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
        cp.cpSpaceRemoveShape(self.space, self.held)
        self.held = None

    def forget_contacts(self, dt: float) -> None:
        """After an aborted move, part the shapes and step until Chipmunk drops the
        ignored contact from its cache, so it cannot hide a contact in a later move."""
        cp.cpBodySetVelocity(self.gripper, (0.0, 0.0))
        cp.cpBodySetPosition(self.gripper, (1e9, 1e9))
        step, handle = _RAW_STEP, self.space
        for _ in range(cp.cpSpaceGetCollisionPersistence(self.space) + 2):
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
        return (x / MM, y / MM, cp.cpBodyGetAngle(self.bin))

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
