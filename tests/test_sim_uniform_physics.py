"""Issue 33's physics of an off-lattice object, against geometry written here.

* The grasp window: an open gripper coming straight down at a lattice xy ``g`` next
  to an object standing at a continuous ``o``, then engaging. From the scene's
  numbers alone, with ``d = |g - o|``: ``d <= capture`` the fingers pass around the
  object and close on it (first grasp, the object centred under the gripper);
  ``capture < d < finger r + object r`` a finger lands on it (knocked over);
  otherwise nothing touches and the engage closes on air (engaged and empty).
* The missed-contact check of ``test_sim_physics`` (its swept geometry, with the
  fingers' capture added) over random continuous object and bin positions.
* With ``capture = 0`` the surround and grasp predicates are the ones before
  issue 33 (written out here), so lattice scenes keep their transitions.
"""

from __future__ import annotations

import math
import random
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from test_sim_physics import BAND, CLEAR, swept_depth
from test_sim_properties import SEQUENCES, run, transition_bits

from uarm_tui.sim.config import MISSABLE_DEPTH, SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.factory import scene_from_mapping
from uarm_tui.sim.interface import Place
from uarm_tui.sim.lattice import Lattice
from uarm_tui.sim.model import SceneModel
from uarm_tui.sim.physics import World, _surrounds
from uarm_tui.sim.state import ArmState

ROOT = Path(__file__).parents[1]
TABLE = tomllib.loads((ROOT / "scenes" / "anywhere.toml").read_text())["scene"]
SCENES = {
    "anywhere (relative moves)": scene_from_mapping(TABLE),
    "anywhere, lattice moves": scene_from_mapping({**TABLE, "actions": "lattice"}),
}
ENVS = {name: PickPlaceEnv(scene) for name, scene in SCENES.items()}
EPS = 1e-9
MARGIN = 1e-6  # m: positions this close to a window's edge are left out (the code's tolerances are 1e-9)
EXAMPLES = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --- the scene's numbers, by hand ------------------------------------------------------
def lattice_xs(lo: float, hi: float, step: float) -> list[float]:
    return [lo + k * step for k in range(int(round((hi - lo) / step)) + 1)]


def reachable_xy(scene: SceneConfig) -> list[tuple[float, float]]:
    """The lattice xy the gripper can stand over: all with relative moves, the
    interior ones with lattice moves (whose targets leave out the faces)."""
    xs, ys = lattice_xs(*scene.x_range, scene.step), lattice_xs(*scene.y_range, scene.step)
    if not scene.relative:
        xs, ys = xs[1:-1], ys[1:-1]
    return [(x, y) for x in xs for y in ys]


def object_box(scene: SceneConfig):
    """Where a uniform object's centre may be: its footprint inside the space and
    the centre within the box of the lattice xy the gripper reaches."""
    pts = reachable_xy(scene)
    r = scene.object.radius
    (x0, x1), (y0, y1) = scene.x_range, scene.y_range
    return ((max(x0 + r, min(p[0] for p in pts)), min(x1 - r, max(p[0] for p in pts))),
            (max(y0 + r, min(p[1] for p in pts)), min(y1 - r, max(p[1] for p in pts))))


def outline_distance(scene: SceneConfig, p, bin_xy) -> float:
    b = scene.bin
    dx = max(abs(p[0] - bin_xy[0]) - b.half_width, 0.0)
    dy = max(abs(p[1] - bin_xy[1]) - b.half_depth, 0.0)
    return math.hypot(dx, dy)


def expected_grasp(scene: SceneConfig, g, o) -> str:
    """The grasp window's outcome by plane geometry alone."""
    d = math.hypot(g[0] - o[0], g[1] - o[1])
    if d <= scene.gripper.capture:
        return "grasped"
    if d < scene.gripper.radius + scene.object.radius:
        return "knocked"
    return "untouched"


def grasp_height(scene: SceneConfig) -> int:
    """The lowest lattice level whose tip is between the object's base and top."""
    return next(k for k in range(1, 100) if 0 < k * scene.step < scene.object.height)


# --- 1. the grasp window ------------------------------------------------------------------
EDGES = [0.0145 - 3e-6, 0.0145 + 3e-6, 0.015 - 3e-6, 0.015 + 3e-6]  # a few micrometres either side of each edge
DISTANCE = st.one_of(  # each window as often as the others, and its edges
    st.floats(0.0, 0.0145), st.floats(0.0145, 0.015), st.floats(0.015, 0.022), st.sampled_from(EDGES),
)


@pytest.mark.parametrize("name", sorted(SCENES))
@EXAMPLES
@given(g_index=st.integers(0, 10_000), d=DISTANCE, angle=st.floats(0.0, 2 * math.pi), seed=st.integers(0, 3))
def test_the_grasp_window_agrees_with_plane_geometry(name, g_index, d, angle, seed):
    scene, env = SCENES[name], ENVS[name]
    assert scene.gripper.capture == 0.0145 and scene.gripper.radius + scene.object.radius == pytest.approx(0.015)
    points = reachable_xy(scene)
    g = points[g_index % len(points)]
    o = (round(g[0] + d * math.cos(angle), 6), round(g[1] + d * math.sin(angle), 6))
    (ox0, ox1), (oy0, oy1) = object_box(scene)
    assume(ox0 <= o[0] <= ox1 and oy0 <= o[1] <= oy1)
    d = math.hypot(g[0] - o[0], g[1] - o[1])  # the rounded position's distance
    limits = (scene.gripper.capture, scene.gripper.radius + scene.object.radius)
    assume(all(abs(d - edge) > MARGIN for edge in limits))
    # the bin at the far end of its range: clear of the object and of the gripper's column
    b = scene.bin
    (x0, x1), (y0, y1) = scene.x_range, scene.y_range
    bx = x0 + b.half_width if o[0] > (x0 + x1) / 2 else x1 - b.half_width
    bin_xy = (round(bx, 6), round((y0 + y1) / 2, 6))
    assume(outline_distance(scene, g, bin_xy) > scene.gripper.radius + 0.002)
    lat = env.lattice
    top = lat.index_of(scene.start[2], 2)
    ix, iy = lat.index_of(g[0], 0), lat.index_of(g[1], 1)
    env.reset(seed=seed, options={"object": o, "bin": bin_xy, "gripper": (ix, iy, top)})
    low = grasp_height(scene)
    if scene.relative:
        descent = [lat.relative_action(2, -1)] * (top - low)
    else:
        descent = [lat.move_action(ix, iy, low)]
    want = expected_grasp(scene, g, o)
    event(want)
    rules = []
    for a in descent:
        _, _, ended, _, info = env.step(a)
        rules.append(info["rule_name"])
        if ended:
            break
    if want == "knocked":
        assert rules[:-1] == ["default"] * (len(rules) - 1)
        assert rules[-1] in ("toppled", "outside"), (g, o, d, rules)
        (x0, x1), (y0, y1) = scene.x_range, scene.y_range
        ox, oy, _ = info["object"]
        assert (rules[-1] == "outside") == (not (x0 <= ox <= x1 and y0 <= oy <= y1))
        return
    assert rules == ["default"] * len(descent), (g, o, d, rules)
    assert info["object"][:2] == o  # nothing touched it on the way down
    _, reward, ended, _, info = env.step(lat.engage)
    gx, gy, gz = info["gripper"]
    assert (gx, gy) == pytest.approx(g, abs=EPS) and gz == pytest.approx(low * scene.step, abs=EPS)
    if want == "grasped":
        assert (info["rule_name"], reward, ended) == ("first_grasp", 5.0, False), (g, o, d)
        assert info["state"]["object"] == "held"
        assert info["object"][:2] == pytest.approx(g, abs=EPS)  # centred under the fingers
    else:
        assert (info["rule_name"], reward, ended) == ("engaged_empty", -3.0, False), (g, o, d)
        assert info["object"][:2] == o


def test_the_grasp_window_sees_all_three_outcomes():
    """The window above is narrow (0.5 mm of knocks): each outcome happens."""
    scene = SCENES["anywhere (relative moves)"]
    g = (-0.26, -0.10)
    got = {expected_grasp(scene, g, (g[0] + d, g[1])) for d in (0.0, 0.0101, 0.0147, 0.0152)}
    assert got == {"grasped", "knocked", "untouched"}


@pytest.mark.parametrize("name", sorted(SCENES))
def test_a_grasped_object_released_outside_the_bin_stands_under_the_gripper(name):
    """After the first grasp the object is on the lattice: lifted, moved one step
    and released away from the bin, it stands at the gripper's lattice xy."""
    scene, env = SCENES[name], ENVS[name]
    lat = env.lattice
    g, o, bin_xy = (-0.30, -0.10), (-0.3093, -0.1071), (-0.205, -0.10)
    top, low = lat.index_of(scene.start[2], 2), grasp_height(scene)
    ix, iy = lat.index_of(g[0], 0), lat.index_of(g[1], 1)
    env.reset(options={"object": o, "bin": bin_xy, "gripper": (ix, iy, top)})
    if scene.relative:
        plan = [lat.relative_action(2, -1)] * (top - low) + [lat.engage, lat.relative_action(2, 1), lat.relative_action(1, 1)]
    else:
        plan = [lat.move_action(ix, iy, low), lat.engage, lat.move_action(ix, iy, low + 1), lat.move_action(ix, iy + 1, low + 1)]
    for a in plan:
        _, _, ended, _, info = env.step(a)
        assert not ended
    _, reward, ended, _, info = env.step(lat.disengage)
    assert (info["rule_name"], ended) == ("missed_bin", False)
    assert info["object"] == pytest.approx((g[0], g[1] + scene.step, 0.0), abs=EPS)
    assert env.state.grasped and env.state.place == Place.STANDING


# --- 2. no missed contact over random continuous positions --------------------------------
def random_moves(scene: SceneConfig, n: int, seed: int):
    """``n`` random moves: a lattice start and one of its moves (relative: one step;
    lattice: to any target), open, engaged or holding at a grasp level, the object
    anywhere in its range (half the time within 3 cm of the move's xy) and the bin
    anywhere in its range. Starts already overlapping something are left out, as
    in ``test_sim_physics``, except an open gripper around the object (it may be
    there: it came down within capture)."""
    rng = random.Random(seed)
    lat = Lattice(scene)
    (ox0, ox1), (oy0, oy1) = object_box(scene)
    b = scene.bin
    (x0, x1), (y0, y1) = scene.x_range, scene.y_range
    levels = int(round(scene.object.height / scene.step)) - 1
    out = []
    while len(out) < n:
        cell = rng.randrange(lat.n_cells)
        start = lat.cell_point(cell)
        a = rng.randrange(lat.n_moves)
        target = lat.cell_point(lat.move_target(cell, a)) if scene.relative else lat.target(a)
        if target == start:
            continue
        engaged, hang = rng.choice([(False, None), (True, None)] + [(True, k * scene.step) for k in range(1, levels + 1)])
        obj = None
        if hang is None:
            if rng.random() < 0.5:
                t = rng.random()
                c = (start[0] + (target[0] - start[0]) * t, start[1] + (target[1] - start[1]) * t)
                obj = (c[0] + rng.uniform(-0.03, 0.03), c[1] + rng.uniform(-0.03, 0.03))
                if not (ox0 <= obj[0] <= ox1 and oy0 <= obj[1] <= oy1):
                    continue
            else:
                obj = (rng.uniform(ox0, ox1), rng.uniform(oy0, oy1))
            obj = (round(obj[0], 6), round(obj[1], 6))
        bin_xy = (round(rng.uniform(x0 + b.half_width, x1 - b.half_width), 6),
                  round(rng.uniform(y0 + b.half_depth, y1 - b.half_depth), 6))
        if obj is not None and outline_distance(scene, obj, bin_xy) < scene.object.radius:
            continue  # the object would stand in the bin's wall
        if hang is not None and start[2] < hang - EPS:
            continue
        around = (not engaged and obj is not None
                  and math.hypot(start[0] - obj[0], start[1] - obj[1]) <= scene.gripper.capture)
        at_rest = swept_depth(scene, start, start, not around, hang, obj, bin_xy)
        if at_rest > 0:
            continue
        out.append((start, target, engaged, hang, obj, bin_xy))
    return out


@pytest.mark.parametrize("name", sorted(SCENES))
def test_no_contact_is_missed_and_none_invented_over_random_continuous_moves(name):
    """Every random move within ``BAND`` of touching and one in twenty of the rest:
    the stepped detection sees every contact deeper than ``MISSABLE_DEPTH``, the
    swept queries every contact at all (and every one the stepped detection
    sees), and neither reports a move that stays ``CLEAR`` of everything."""
    scene = SCENES[name]
    world, stepped = World(scene), World(scene, detect="stepped")
    rng = random.Random(11)
    missed, invented, depths = [], [], []
    for move in random_moves(scene, 10_000, seed=5):
        depth = swept_depth(scene, *move)
        if not (abs(depth) < BAND or rng.random() < 0.05):
            continue
        depths.append(depth)
        contact = stepped.move(*move, resolve=False) is None
        swept = world.touches(*move)
        if depth > MISSABLE_DEPTH and not contact:
            missed.append((depth, "stepped", move))
        if (depth > 1e-9 or contact) and not swept:
            missed.append((depth, "swept", move))
        if depth < -CLEAR and (contact or swept):
            invented.append((depth, move))
        if (world.move(*move, resolve=False) is None) != contact:
            invented.append((depth, "move(resolve=False) is not the stepped detection", move))
    near = [d for d in depths if abs(d) < BAND]
    # not vacuous: near contacts and near misses of both signs
    assert sum(d > MISSABLE_DEPTH for d in near) > 100 and sum(d < -CLEAR for d in near) > 100
    assert not missed, f"{len(missed)} of {len(depths)} missed, e.g. {max(missed, key=lambda m: m[0])}"
    assert not invented, f"{len(invented)} of {len(depths)} invented, e.g. {invented[0]}"


def test_an_open_gripper_around_the_object_moving_sideways_knocks_it():
    """The fingers came down around an off-centre object: any move but straight
    up or down takes a finger through it (the reference says so; so must the model)."""
    scene = SCENES["anywhere (relative moves)"]
    world = World(scene)
    start, obj, bin_xy = (-0.30, -0.10, 0.02), (-0.2905, -0.1043), (-0.205, -0.10)
    for target in ((-0.28, -0.10, 0.02), (-0.30, -0.08, 0.02), (-0.32, -0.10, 0.02)):
        assert swept_depth(scene, start, target, False, None, obj, bin_xy) > 0
        assert world.touches(start, target, False, None, obj, bin_xy)
        res = world.move(start, target, False, None, obj, bin_xy)
        assert res is not None and res.knocked
    for target in ((-0.30, -0.10, 0.04), (-0.30, -0.10, 0.14)):
        assert swept_depth(scene, start, target, False, None, obj, bin_xy) < 0
        assert not world.touches(start, target, False, None, obj, bin_xy)


@pytest.mark.parametrize("d", [0.0135, 0.014, 0.0144])
def test_leaving_an_off_centre_object_straight_away_from_it_knocks_it(d):
    """Found by the check above (fixed in ``physics.py``): the fingers came down
    around an object ``d`` off their centre, so they overlap it by ``r + r - d``
    (under one 2 mm substep); a move straight away from it cleared it within the
    first substep and was let through untouched. Through the environment: toppled."""
    scene, env = SCENES["anywhere (relative moves)"], ENVS["anywhere (relative moves)"]
    lat = env.lattice
    g = (-0.24, -0.12)
    o = (g[0], round(g[1] + d, 6))
    top, low = lat.index_of(scene.start[2], 2), grasp_height(scene)
    env.reset(options={"object": o, "bin": (-0.315, -0.10), "gripper": (lat.index_of(g[0], 0), lat.index_of(g[1], 1), top)})
    for _ in range(top - low):
        assert env.step(lat.relative_action(2, -1))[4]["rule_name"] == "default"
    move = ((g[0], g[1], low * scene.step), (g[0], g[1] - scene.step, low * scene.step), False, None, o, (-0.315, -0.10))
    assert swept_depth(scene, *move) == pytest.approx(scene.gripper.radius + scene.object.radius - d)
    _, reward, ended, _, info = env.step(lat.relative_action(1, -1))
    assert (info["rule_name"], reward, ended) == ("toppled", -10.0, True)
    assert World(scene, detect="stepped").move(*move, resolve=False) is None


# --- 3. capture = 0 is the lattice's old rule ---------------------------------------------
def old_surrounds(start, target, engaged, object_xy) -> bool:
    """``physics._surrounds`` before issue 33 (commit a62a29d), copied."""
    H = 1e-9
    return (
        not engaged
        and object_xy is not None
        and abs(start[0] - target[0]) < H
        and abs(start[1] - target[1]) < H
        and abs(start[0] - object_xy[0]) < H
        and abs(start[1] - object_xy[1]) < H
    )


COORD = st.one_of(st.sampled_from([-0.30, -0.28, -0.10, -0.3 + 1e-10, -0.3 + 2e-9]), st.floats(-0.35, -0.05))
POINT = st.tuples(COORD, COORD, st.sampled_from([0.0, 0.02, 0.06]))


@settings(max_examples=400, deadline=None)
@given(POINT, POINT, st.booleans(), st.one_of(st.none(), st.tuples(COORD, COORD)), st.booleans())
def test_surrounds_with_capture_0_is_the_old_predicate(start, target, engaged, object_xy, vertical):
    if vertical:
        target = (start[0], start[1], target[2])
    if object_xy is not None and vertical and engaged is False:
        object_xy = (start[0] + (object_xy[0] + 0.3) * 1e-8, object_xy[1])  # near the column too
    assert _surrounds(start, target, engaged, object_xy, 0.0) == old_surrounds(start, target, engaged, object_xy)
    assert _surrounds(start, target, engaged, object_xy) == old_surrounds(start, target, engaged, object_xy)


def old_can_grasp(model: SceneModel, s: ArmState) -> bool:
    """``SceneModel.can_grasp`` before issue 33 (commit a62a29d), copied."""
    if s.engaged or s.place != Place.STANDING:
        return False
    x, y, z = model.lattice.cell_point(s.gripper)
    ox, oy = model.lattice.xy_point(s.slot)
    same_xy = abs(x - ox) < 1e-9 and abs(y - oy) < 1e-9
    return same_xy and 1e-9 < z < model.scene.object.height - 1e-9


def test_the_default_scene_grasps_by_the_old_rule_in_every_standing_state():
    model = SceneModel(cache=False)
    assert model.scene.gripper.capture == 0.0 and model.start_objects is None
    lat = model.lattice
    checked = 0
    for cell in range(lat.n_cells):
        for slot in range(lat.n_xy):
            for engaged in (False, True):
                for grasped in (False, True):
                    s = ArmState(cell, engaged, Place.STANDING, slot, grasped, 0)
                    assert model.can_grasp(s) == old_can_grasp(model, s), s
                    assert model.standing_xy(s) == lat.xy_point(slot)
                    checked += 1
    assert checked > 10_000


def test_the_default_scene_digest_is_the_shipped_tables():
    """The default scene (capture 0 is left out of the digest) is the one the
    shipped table was trained for: its manifest says so."""
    import json

    import numpy as np

    for path in (ROOT / "saved_tables" / "default.npz", ROOT / "uarm_tui" / "data" / "default.npz"):
        with np.load(path, allow_pickle=False) as arrays:
            manifest = json.loads(arrays["manifest"].tobytes().decode())
        assert manifest["scene_digest"] == SceneConfig().digest()
        assert manifest["scene"] == SceneConfig().to_dict()


CAPTURED = scene_from_mapping({"gripper": {"capture": 0.01}})


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(SEQUENCES)
def test_a_capture_below_the_step_leaves_a_lattice_scenes_transitions_as_they_were(actions):
    """On the lattice an object stands on a lattice xy, so a capture under one step
    (1 cm here, the default scene's step is 2 cm) admits only the object's own xy:
    every transition of random action sequences equals the default scene's, bit for bit."""
    plain = run(PickPlaceEnv(cache=False), actions)
    wide = run(PickPlaceEnv(CAPTURED, cache=False), actions)
    assert [transition_bits(t) for *_, t in plain] == [transition_bits(t) for *_, t in wide]


def test_a_capture_below_the_step_grasps_and_bounds_every_lattice_state_as_before():
    plain, captured = SceneModel(cache=False), SceneModel(CAPTURED, cache=False)
    lat = plain.lattice
    for cell in range(lat.n_cells):
        for slot in range(lat.n_xy):
            for engaged in (False, True):
                for grasped in (False, True):
                    s = ArmState(cell, engaged, Place.STANDING, slot, grasped, 0)
                    assert captured.can_grasp(s) == plain.can_grasp(s) and captured.over_object(s) == plain.over_object(s)
                    assert captured.grasp_xy(s) == plain.grasp_xy(s)
                    assert captured.lower_bound(s) == plain.lower_bound(s), s
