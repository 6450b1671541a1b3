"""The scene's bodies in a Chipmunk space, described once and built by Chipmunk's own calls.

Both the stepped rig and the never-stepped probe build from :class:`BodyPlan` (docs/simulator.md, "Exact and fast")."""

from __future__ import annotations

import dataclasses
from typing import Any

# Chipmunk's own calls (pymunk 7's cffi module), for speed and for one safe teardown:
# pymunk's wrappers are reference cycles (each holds a handle to itself) freed one
# by one by whichever thread's garbage collector finds them, which aborted Chipmunk
# when it freed a body while another thread freed its space (tests/test_sim_threads.py)
from pymunk._chipmunk import ffi
from pymunk._chipmunk import lib as cp

from uarm_tui.sim.config import SceneConfig

__all__ = ["ffi", "cp", "MM", "GRIPPER", "OBJECT", "HELD_OBJECT", "BIN", "CAT", "ALL_BITS", "BodyPlan", "Bodies"]

MM = 1000.0  # Pymunk works in millimetres (its default slop and tolerances suit that scale)
GRIPPER, OBJECT, HELD_OBJECT, BIN = 1, 2, 3, 4  # collision types
CAT = {GRIPPER: 1, OBJECT: 2, HELD_OBJECT: 4, BIN: 8}  # filter category bits
ALL_BITS = 0xFFFFFFFF  # a ShapeFilter's default categories and mask
FRICTION = 0.5  # the object's and the walls' (no bounce)


@dataclasses.dataclass(frozen=True)
class BodyPlan:
    """The scene's bodies in Pymunk's units: the fingers' disc, the object's, and the
    bin's four walls around its centre (segments between ``corners``, ``wall_r`` thick)."""

    finger_r: float
    object_r: float
    object_mass: float
    bin_mass: float
    corners: tuple[tuple[float, float], ...]
    wall_r: float
    damping: float

    @classmethod
    def of(cls, scene: SceneConfig) -> BodyPlan:
        g, o, b = scene.gripper, scene.object, scene.bin
        hx, hy = (b.half_width - b.wall / 2) * MM, (b.half_depth - b.wall / 2) * MM
        return cls(
            finger_r=g.radius * MM, object_r=o.radius * MM, object_mass=o.mass, bin_mass=b.mass,
            corners=((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)), wall_r=b.wall / 2 * MM,
            damping=scene.physics.damping,
        )


class Bodies:
    """One Chipmunk space and the bodies and shapes added to it, freed all at once in
    the thread that drops it (never one by one by another thread's collector).

    The ``add_*`` methods make exactly the calls pymunk's ``Space``, ``Body``,
    ``Circle``, ``Segment`` and ``space.add`` make, in the same order. ``moving``
    bodies are dynamic, with mass; otherwise kinematic (placed, never pushed)."""

    def __init__(self, plan: BodyPlan, damping: bool) -> None:
        self.plan = plan
        self.space = cp.cpSpaceNew()
        if damping:
            cp.cpSpaceSetDamping(self.space, plan.damping)
        self.bodies: list[Any] = []
        self.shapes: list[Any] = []

    def __del__(self) -> None:
        try:
            cp.cpSpaceFree(self.space)
            for shape in self.shapes:
                cp.cpShapeFree(shape)
            for body in self.bodies:
                cp.cpBodyFree(body)
        except (AttributeError, TypeError):  # pragma: no cover - interpreter shutdown
            pass

    def _shape(self, shape: Any, kind: int, filtered: bool = True) -> Any:
        cp.cpShapeSetCollisionType(shape, kind)
        if filtered:
            cp.cpShapeSetFilter(shape, (0, CAT[kind], ALL_BITS))
            cp.cpShapeSetFriction(shape, FRICTION)
        self.shapes.append(shape)
        return shape

    def add_gripper(self, holding: bool) -> tuple[Any, Any, Any]:
        """The kinematic gripper, its fingers and (``holding``) the held object's disc."""
        gripper = cp.cpBodyNewKinematic()
        finger = self._shape(cp.cpCircleShapeNew(gripper, self.plan.finger_r, (0.0, 0.0)), GRIPPER, filtered=False)
        cp.cpSpaceAddBody(self.space, gripper)
        cp.cpSpaceAddShape(self.space, finger)
        self.bodies.append(gripper)
        held = None
        if holding:
            held = self._shape(cp.cpCircleShapeNew(gripper, self.plan.object_r, (0.0, 0.0)), HELD_OBJECT, filtered=False)
            cp.cpSpaceAddShape(self.space, held)
        return gripper, finger, held

    def add_object(self, moving: bool) -> Any:
        """The standing object (at the origin until placed)."""
        p = self.plan
        if moving:
            body = cp.cpBodyNew(p.object_mass, cp.cpMomentForCircle(p.object_mass, 0.0, p.object_r, (0.0, 0.0)))
        else:
            body = cp.cpBodyNewKinematic()
        shape = self._shape(cp.cpCircleShapeNew(body, p.object_r, (0.0, 0.0)), OBJECT)
        cp.cpSpaceAddBody(self.space, body)
        cp.cpSpaceAddShape(self.space, shape)
        self.bodies.append(body)
        return body

    def add_bin(self, moving: bool, xy: tuple[float, float] | None) -> Any:
        """The bin: four segment walls on one body, centred on ``xy`` (``None``: at the origin until placed)."""
        p = self.plan
        if moving:
            (hx, hy) = p.corners[2]
            body = cp.cpBodyNew(p.bin_mass, cp.cpMomentForBox(p.bin_mass, 2 * hx, 2 * hy))
        else:
            body = cp.cpBodyNewKinematic()
        if xy is not None:
            cp.cpBodySetPosition(body, (xy[0] * MM, xy[1] * MM))
        c = p.corners
        walls = [self._shape(cp.cpSegmentShapeNew(body, c[i], c[(i + 1) % 4], p.wall_r), BIN) for i in range(4)]
        cp.cpSpaceAddBody(self.space, body)
        for w in walls:
            cp.cpSpaceAddShape(self.space, w)
        self.bodies.append(body)
        return body
