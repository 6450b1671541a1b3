"""Every contact the physics must see, checked against independent swept geometry.

``swept_depth`` knows nothing of Pymunk or of the simulator's code: from the
scene's numbers alone it computes, for one straight move, how deep the moving
shapes (the fingers, a held object) get into the bodies they overlap in height
(the standing object, the bin's walls, the floor), exactly, over the whole move.
The simulator's stepped contact detection must report a contact for every move
that goes deeper than ``MISSABLE_DEPTH``, its swept queries one for every move
that touches at all and for every move the stepped detection reports, and
neither one for a move that stays clear.
The moves are every move of several scenes (from every lattice point, in every
situation) that comes within 3 mm of touching, where a contact can be missed,
and a seeded sample of the rest, including the scenes the review found missing
contacts in (an off-lattice bin, a longer substep); ``bench/bench_layouts.py
--contacts`` simulates every move. Then the scripted physics cases of issue
11, and issue 19's vertical presses.
"""

from __future__ import annotations

import math
import random

import pytest

from uarm_tui.sim.config import MISSABLE_DEPTH, SceneConfig
from uarm_tui.sim.factory import scene_from_mapping
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.lattice import Lattice
from uarm_tui.sim.model import SceneModel
from uarm_tui.sim.physics import World

EPS = 1e-9
CLEAR = 1e-6  # m: a move that stays this far from everything must make no contact


# --- independent geometry -------------------------------------------------------------
def _point_segment(p, a, b):
    ax, ay = a
    bx, by = b
    px, py = p
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


def _segments_cross(a, b, c, d):
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    return (o1 > 0) != (o2 > 0) and (o3 > 0) != (o4 > 0) and 0 not in (o1, o2, o3, o4)


def _segment_distance(a, b, c, d):
    """Least distance between plane segments ab and cd (points allowed)."""
    if _segments_cross(a, b, c, d):
        return 0.0
    return min(_point_segment(a, c, d), _point_segment(b, c, d), _point_segment(c, a, b), _point_segment(d, a, b))


def _overlap_interval(z0, dz, lo, hi):
    """The t in [0, 1] at which lo < z0 + dz t < hi (open), as (t0, t1) or None."""
    if abs(dz) < 1e-15:
        return (0.0, 1.0) if lo < z0 < hi else None
    ta, tb = sorted(((lo - z0) / dz, (hi - z0) / dz))
    t0, t1 = max(ta, 0.0), min(tb, 1.0)
    return (t0, t1) if t0 < t1 else None


def walls(scene: SceneConfig, bin_xy):
    b = scene.bin
    hx, hy = b.half_width - b.wall / 2, b.half_depth - b.wall / 2
    bx, by = bin_xy
    c = [(bx - hx, by - hy), (bx + hx, by - hy), (bx + hx, by + hy), (bx - hx, by + hy)]
    return [(c[i], c[(i + 1) % 4]) for i in range(4)]


def swept_depth(scene: SceneConfig, start, target, engaged, hang, object_xy, bin_xy) -> float:
    """The deepest overlap (m; negative: the least clearance) of the move with any
    body it overlaps in height at that moment, and the floor."""
    g, o, b = scene.gripper, scene.object, scene.bin
    (sx, sy, sz), (tx, ty, tz) = start, target
    dz = tz - sz

    def path(t0, t1):
        return (sx + (tx - sx) * t0, sy + (ty - sy) * t0), (sx + (tx - sx) * t1, sy + (ty - sy) * t1)

    depths = [-math.inf]
    surround = (
        not engaged and object_xy is not None and abs(sx - tx) < EPS and abs(sy - ty) < EPS
        and (math.hypot(sx - object_xy[0], sy - object_xy[1]) <= g.capture if g.capture
             else abs(sx - object_xy[0]) < EPS and abs(sy - object_xy[1]) < EPS)
    )  # an open gripper moving vertically at the object's xy (within the fingers' capture) passes around it
    # fingers [z, z + gh] against the bin's walls [0, bh] and the standing object [0, oh]
    span = _overlap_interval(sz, dz, EPS - g.height, b.height - EPS)
    if span:
        p, q = path(*span)
        depths += [g.radius + b.wall / 2 - _segment_distance(p, q, c, d) for c, d in walls(scene, bin_xy)]
    if object_xy is not None and not surround:
        span = _overlap_interval(sz, dz, EPS - g.height, o.height - EPS)
        if span:
            p, q = path(*span)
            depths.append(g.radius + o.radius - _segment_distance(p, q, object_xy, object_xy))
    if hang is not None:  # the held object [z - hang, z - hang + oh] against the walls, and the floor
        span = _overlap_interval(sz, dz, hang + EPS - o.height, hang + b.height - EPS)
        if span:
            p, q = path(*span)
            depths += [o.radius + b.wall / 2 - _segment_distance(p, q, c, d) for c, d in walls(scene, bin_xy)]
        depths.append(hang - min(sz, tz))  # below the floor by this much
    return max(depths)


def start_overlaps(scene, start, hang, object_xy, bin_xy) -> bool:
    """A start no episode can be in: something already overlapping in plane and height."""
    return swept_depth(scene, start, start, True, hang, object_xy, bin_xy) > 0


# --- the scenes and the moves ------------------------------------------------------------
SCENES = {  # name: ([scene] table, starts sampled or None for every lattice point)
    "default": ({}, None),
    "off-lattice bin": ({"bin": {"x": -0.235, "y": -0.085}}, None),
    "substep 0.0025": ({"physics": {"substep": 0.0025}}, None),
    "fine lattice": ({"step": 0.01}, 20),
    "tall object": ({"object": {"height": 0.06}, "z_range": [0.0, 0.16], "start": [-0.30, -0.10, 0.16]}, None),
}


BAND = 0.003  # m: moves within this of touching are where a contact can be missed


def every_move(scene: SceneConfig, starts: int | None = None):
    """Every move action from every lattice point (or from a seeded sample of
    ``starts`` of them), with the gripper open or engaged and the object standing
    at its place, or holding it at each grasp level."""
    lat = Lattice(scene)
    cells = list(range(lat.n_cells))
    if starts is not None:
        cells = sorted(random.Random(3).sample(cells, starts))
    obj = (scene.object.x, scene.object.y)
    bin_xy = (scene.bin.x, scene.bin.y)
    levels = int(round(scene.object.height / scene.step)) - 1
    situations = [(False, None, obj), (True, None, obj)] + [(True, k * scene.step, None) for k in range(1, levels + 1)]
    for engaged, hang, object_xy in situations:
        for cell in cells:
            start = lat.cell_point(cell)
            if hang is not None and start[2] < hang - EPS:
                continue
            if start_overlaps(scene, start, hang, object_xy, bin_xy):
                continue
            for a in range(lat.n_moves):
                yield start, lat.target(a), engaged, hang, object_xy, bin_xy


def check_moves(scene: SceneConfig, moves, keep) -> tuple[list, list, int]:
    """Simulate the moves ``keep(depth)`` selects; the missed and invented contacts.

    Both detections are checked: the stepped one (``move(resolve=False)``, which
    the swept queries only ever ask when they find a contact) must see every
    contact deeper than ``MISSABLE_DEPTH``; the swept queries (``touches``) every
    contact at all, and every one the stepped detection sees (the resolving runs
    rely on it). Neither may report a move that stays ``CLEAR`` of everything."""
    world, stepped = World(scene), World(scene, detect="stepped")
    missed, invented, checked = [], [], 0
    for move in moves:
        depth = swept_depth(scene, *move)
        if not keep(depth):
            continue
        contact = stepped.move(*move, resolve=False) is None
        swept = world.touches(*move)
        checked += 1
        if depth > MISSABLE_DEPTH and not contact:
            missed.append((depth, ("stepped", move)))
        if (depth > 1e-9 or contact) and not swept:
            missed.append((depth, ("swept", move)))
        if depth < -CLEAR and (contact or swept):
            invented.append((depth, move))
        if (world.move(*move, resolve=False) is None) != contact:
            invented.append((depth, ("move(resolve=False) is not the stepped detection", move)))
    return missed, invented, checked


@pytest.mark.parametrize("name", sorted(SCENES))
def test_no_contact_is_missed_and_none_invented(name):
    """Every move that comes within ``BAND`` of touching, and a seeded sample of
    the others (deep contacts and wide misses), in each scene."""
    table, starts = SCENES[name]
    scene = scene_from_mapping(table)
    rng = random.Random(7)
    moves = every_move(scene, starts)
    missed, invented, checked = check_moves(scene, moves, lambda d: abs(d) < BAND or rng.random() < 0.01)
    assert checked > 300
    assert not missed, f"{len(missed)} of {checked} missed, deepest {max(missed)}"
    assert not invented, f"{len(invented)} of {checked} invented, e.g. {invented[0]}"


def test_the_swept_check_can_fail():
    """The check above is not vacuous: near misses and near contacts of both signs."""
    scene = scene_from_mapping(SCENES["off-lattice bin"][0])
    depths = [swept_depth(scene, *m) for m in every_move(scene)]
    near = [d for d in depths if abs(d) < BAND]
    assert sum(d > MISSABLE_DEPTH for d in near) > 50 and sum(d < -CLEAR for d in near) > 50


# --- the three physics fixes, scripted -------------------------------------------------
def _move(env, x, y, z):
    lat = env.lattice
    return lat.move_action(lat.index_of(x, 0), lat.index_of(y, 1), lat.index_of(z, 2))


def test_nothing_passes_below_the_floor():
    """The tall object is grasped two levels up (hang 0.04); going down to z = 0.02
    would put its base at -0.02: it hits the floor, topples there, and the episode
    ends (rule 2), with the object at z = 0."""
    scene = scene_from_mapping(SCENES["tall object"][0])
    env = PickPlaceEnv(scene, cache=False)
    env.reset(seed=0)
    for a in (_move(env, -0.30, -0.10, 0.04), env.lattice.engage, _move(env, -0.30, -0.10, 0.08),
              _move(env, -0.28, -0.10, 0.08)):
        _, _, terminated, _, info = env.step(a)
        assert not terminated
    assert info["state"]["grasp_level"] == 2
    _, reward, terminated, _, info = env.step(_move(env, -0.28, -0.10, 0.02))
    assert terminated and info["rule_name"] == "toppled" and reward == -10
    x, y, z = info["object"]
    assert z == 0.0 and abs(x + 0.28) < 1e-9 and abs(y + 0.10) < 1e-9  # it hit the floor below the gripper at z = 0.04


def test_a_closed_gripper_pressing_down_topples_the_object_where_it_stands():
    env = PickPlaceEnv(cache=False)
    env.reset(seed=0)
    env.step(env.lattice.engage)  # closed, empty, straight above the object
    _, reward, terminated, _, info = env.step(_move(env, -0.30, -0.10, 0.02))
    assert terminated and info["rule_name"] == "toppled"
    x, y, _ = info["object"]
    assert math.hypot(x - env.scene.object.x, y - env.scene.object.y) < 1e-9  # not pushed sideways
    assert info["bin"] == (env.scene.bin.x, env.scene.bin.y, 0.0)


def test_pressing_down_onto_the_rim_displaces_the_bin_where_it_stands():
    env = PickPlaceEnv(cache=False)
    env.reset(seed=0)
    env.step(_move(env, -0.26, -0.08, 0.12))  # above the bin's west wall (x = -0.255 +- 0.0025)
    _, _, terminated, _, info = env.step(_move(env, -0.26, -0.08, 0.06))
    assert terminated and info["rule_name"] == "bin_displaced"
    assert info["bin"] == (env.scene.bin.x, env.scene.bin.y, 0.0)


@pytest.mark.parametrize("z, rule", [(0.10, "in_bin"), (0.08, "bin_displaced")])
def test_a_carried_object_level_with_the_rim_passes_over_it(z, rule):
    """The documented knife-edge: grasped one level up, carried level at z = 0.10,
    the object's base is exactly at the rim (0.08) and passes; lower, it hits."""
    env = PickPlaceEnv(cache=False)
    env.reset(seed=0)
    for a in (_move(env, -0.30, -0.10, 0.02), env.lattice.engage, _move(env, -0.30, -0.10, z),
              _move(env, -0.24, -0.10, z), env.lattice.disengage):
        _, _, terminated, _, info = env.step(a)
        if terminated:
            break
    assert info["rule_name"] == rule


PRESS_SCENES = {  # name: [scene] table
    "lattice": {},
    "relative": {"actions": "relative"},
    "fine lattice": {"step": 0.01},  # neighbouring xy overlap the object: open presses too
    "fine relative": {"step": 0.01, "actions": "relative"},
}


def vertical_presses(model):
    """Every vertical move onto the standing object from a height at or above its
    top (the fingers' base exactly on it included) to one below it, open or
    closed, from every lattice xy whose fingers overlap the object in the plane
    (an open gripper at the object's own xy surrounds it instead: left out)."""
    scene, lat = model.scene, model.lattice
    o, g = scene.object, scene.gripper
    start = model.start_state
    for cell in range(lat.n_cells):
        x, y, z = lat.cell_point(cell)
        apart = math.hypot(x - o.x, y - o.y)
        if apart >= g.radius + o.radius or z < o.height - EPS:
            continue
        for engaged in (False, True):
            if not engaged and apart < EPS:
                continue
            for a in range(lat.n_moves):
                if lat.blocked(cell, a):
                    continue
                tx, ty, tz = lat.cell_point(lat.move_target(cell, a))
                if abs(tx - x) < EPS and abs(ty - y) < EPS and tz < o.height - EPS:
                    yield start._replace(gripper=cell, engaged=engaged), a


@pytest.mark.parametrize("name", sorted(PRESS_SCENES))
def test_a_vertical_press_topples_the_object_where_it_stands(name):
    """Issue 19: from the object's top (its first substep already overlaps the
    object) the press was missed and the object shoved 10 mm in +x; from higher up
    it was found. Every such press, open or closed, lattice and relative moves."""
    model = SceneModel(scene_from_mapping(PRESS_SCENES[name]), cache=False)
    o = model.scene.object
    presses = list(vertical_presses(model))
    assert len(presses) >= {"lattice": 6, "relative": 1, "fine lattice": 500, "fine relative": 17}[name]
    wrong = []
    for s, a in presses:
        t = model.step(s, a)
        ox, oy, oz = t.object
        if t.rule.name != "toppled" or math.hypot(ox - o.x, oy - o.y) > 1e-9 or t.bin != model.bin_pose(s):
            wrong.append((model.lattice.cell_point(s.gripper), s.engaged, model.lattice.label(a), t.rule.name, t.object))
    assert not wrong, f"{len(wrong)} of {len(presses)} presses, e.g. {wrong[:3]}"


def test_the_press_of_issue_19_as_reported():
    """Relative moves: down to the object's top, close, down once more."""
    env = PickPlaceEnv(scene_from_mapping({"actions": "relative"}), cache=False)
    env.reset(seed=0)
    for a in [5] * 5 + [6]:
        env.step(a)
    _, _, terminated, _, info = env.step(5)
    assert terminated and info["rule_name"] == "toppled"
    assert math.hypot(info["object"][0] + 0.30, info["object"][1] + 0.10) < 1e-9 and info["object"][2] == 0.0
