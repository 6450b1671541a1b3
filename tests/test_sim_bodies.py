"""The scene's bodies are described once: the rig and the probe build the same bodies.

Both spaces are read back through Chipmunk's getters and compared with the scene's
own numbers (metres to millimetres), not with ``BodyPlan``; and the one stepping
loop's substeps are checked against their definition."""

from __future__ import annotations

import math

from pymunk._chipmunk import lib as cp

from uarm_tui.sim.bodies import BodyPlan
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.moves import substeps
from uarm_tui.sim.probe import Probe
from uarm_tui.sim.rig import Rig

SCENE = SceneConfig()


def _geometry(space_bodies) -> tuple[list[float], list[tuple[float, float, float, float, float]]]:
    """(circle radii, wall segments (ax, ay, bx, by, r)) of a ``Bodies``, in the order added."""
    circles, walls = [], []
    for shape in space_bodies.shapes:
        if cp.cpShapeGetBody(shape) in space_bodies.bodies[-1:]:  # the bin's walls
            a, b = cp.cpSegmentShapeGetA(shape), cp.cpSegmentShapeGetB(shape)
            walls.append((a.x, a.y, b.x, b.y, cp.cpSegmentShapeGetRadius(shape)))
        else:
            circles.append(cp.cpCircleShapeGetRadius(shape))
    return circles, walls


def test_the_rig_and_the_probe_hold_the_scenes_bodies():
    b, o, g = SCENE.bin, SCENE.object, SCENE.gripper
    hx, hy = 1000 * (b.half_width - b.wall / 2), 1000 * (b.half_depth - b.wall / 2)
    corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    expected_walls = [(*corners[i], *corners[(i + 1) % 4], 1000 * b.wall / 2) for i in range(4)]
    rig, probe = Rig(SCENE, holding=False, resolve=True), Probe(SCENE)
    rig_circles, rig_walls = _geometry(rig.world)
    probe_circles, probe_walls = _geometry(probe._world)
    for got in (rig_walls, probe_walls):
        assert [tuple(round(v, 9) for v in w) for w in got] == [tuple(round(v, 9) for v in w) for w in expected_walls]
    assert [round(r, 9) for r in rig_circles] == [round(1000 * g.radius, 9), round(1000 * o.radius, 9)]
    assert [round(r, 9) for r in probe_circles] == [round(1000 * o.radius, 9)]
    # the rig's bodies are dynamic with the scene's masses; the probe's are placed, never pushed
    assert math.isclose(cp.cpBodyGetMass(rig.object), o.mass) and math.isclose(cp.cpBodyGetMass(rig.bin), b.mass)
    assert cp.cpBodyGetType(probe.object) == cp.cpBodyGetType(probe.bin) == cp.CP_BODY_TYPE_KINEMATIC
    held = Rig(SCENE, holding=True, resolve=False)
    assert held.object is None and [round(r, 9) for r in _geometry(held.world)[0]] == [
        round(1000 * g.radius, 9), round(1000 * o.radius, 9)]


def test_one_body_plan_is_shared_by_every_space_of_a_world():
    from uarm_tui.sim.physics import World

    world = World(SCENE)
    plans = {id(world._probe._world.plan), *(id(rig.world.plan) for rig in world._fast.values())}
    assert plans == {id(world._bodies)} and world._bodies == BodyPlan.of(SCENE)


def test_the_substeps_of_the_one_stepping_loop():
    start, target, n = (0.0, 0.0, 0.10), (0.0, 0.0, 0.02), 8
    dz = target[2] - start[2]
    level = substeps(start, target, n, None, at_end=False)
    assert [(f0, f1, k) for f0, f1, k, _ in level] == [((k - 1) / n, k / n, k) for k in range(1, n + 1)]
    assert {z for *_, z in level} == {0.10}
    at_end = substeps(start, target, n, None, at_end=True)
    assert [z for *_, z in at_end] == [0.10 + dz * k / n for k in range(1, n + 1)]
    cut = 0.055  # between two substeps' ends: splits the one that straddles it
    split = substeps(start, target, n, (cut,), at_end=False)
    assert len(split) == n + 1 and split[0][0] == 0.0 and split[-1][1] == 1.0
    assert all(a[1] == b[0] for a, b in zip(split, split[1:]))  # contiguous
    assert [k for _, _, k, _ in split].count(0) == 1  # the piece before the crossing ends inside an equal substep
    assert any(math.isclose(f1, (cut - 0.10) / dz) for _, f1, _, _ in split)
    assert all(math.isclose(z, 0.10 + dz * (f0 + f1) / 2) for f0, f1, _, z in split)
