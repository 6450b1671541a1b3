"""The egocentric observation (``[scene] observation = "egocentric"``) and the
held-out layout split (``[scene.layout] held_out``, ``split_seed``).

The view's module docstring (and docs/simulator.md) claim it is Markov in the
reward and the termination of every action, and in the next observation except
in two named places: the face flags after a step along their axis, and the
terminal place (outside vs toppled) of a move that knocks the standing object.
Both ways are checked over many pairs of distinct reachable states sharing an
observation (seeded twin walks in shifted layouts), in a small random scene and
in ``scenes/wide.toml`` with relative moves: what must hold holds, and each
exception is shown to exist.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.sim.config import LayoutSpec, SceneConfig
from uarm_tui.sim.factory import load_scene
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.interface import TERMINAL_PLACES, Place
from uarm_tui.sim.lattice import RELATIVE_MOVES
from uarm_tui.sim.layouts import held_out_split
from uarm_tui.sim.state import ArmState

SCENES = Path(__file__).resolve().parent.parent / "scenes"
RANDOM = LayoutSpec(object="random", bin="random")
SMALL = dataclasses.replace(SceneConfig(), actions="relative", observation="egocentric", layout=RANDOM)
DIGITS = ("place", "object dx", "object dy", "bin dx", "bin dy", "height", "x edges", "y edges", "grip")
X_EDGES, Y_EDGES = DIGITS.index("x edges"), DIGITS.index("y edges")
X_MOVES, Y_MOVES = (0, 1), (2, 3)


def wide(**layout) -> SceneConfig:
    scene = dataclasses.replace(load_scene(SCENES / "wide.toml"), actions="relative", observation="egocentric", bin_sight=0)
    return dataclasses.replace(scene, layout=dataclasses.replace(scene.layout, **layout)) if layout else scene


def shifted(env: PickPlaceEnv, s: ArmState, k: int) -> ArmState | None:
    """``s`` with the gripper, the bin and a standing object all ``k`` lattice steps
    along +x, if the scene has that bin position and the lattice those points."""
    lat, m = env.lattice, env.model
    nx = lat.shape[0]
    ix, iy, iz = lat.cell_indices(s.gripper)
    bx, by = m.bins[s.bin]
    slots = [i for i, (x, y) in enumerate(m.bins) if abs(x - (bx + k * env.scene.step)) < 1e-9 and abs(y - by) < 1e-9]
    if not 0 <= ix + k < nx or not slots:
        return None
    out = s._replace(gripper=lat.cell(ix + k, iy, iz), bin=slots[0])
    if s.place == Place.STANDING:
        ox, oy = lat.xy_indices(s.slot)
        if not 0 <= ox + k < nx:
            return None
        out = out._replace(slot=lat.xy_cell(ox + k, oy))
    return out


def layout_of(env: PickPlaceEnv, obj, bin_xy) -> int | None:
    for lay in env.model.layouts:
        if all(abs(a - b) < 1e-9 for a, b in zip(lay.object + lay.bin, tuple(obj) + tuple(bin_xy))):
            return lay.index
    return None


def grasp_plan(env: PickPlaceEnv, s: ArmState) -> list[int]:
    """From a layout's start: along the top face above the object, down to the
    lowest level, engage (the grasp)."""
    lat = env.lattice
    gx, gy, gz = lat.cell_indices(s.gripper)
    ox, oy = lat.xy_indices(s.slot)
    return [0 if ox > gx else 1] * abs(ox - gx) + [2 if oy > gy else 3] * abs(oy - gy) + [5] * (gz - 1) + [6]


def twin_pairs(env: PickPlaceEnv, walks: int, length: int, seed: int) -> list[tuple[ArmState, ArmState]]:
    """Pairs of distinct *reachable* states sharing an egocentric observation.

    Seeded random walks (contact-free, non-terminal actions) from random layouts,
    each played in lockstep with its twin: the layout shifted k steps along +x,
    whose episode first walks the gripper k steps along the top face (above
    everything) and then repeats the walk's actions. As long as the twin is the
    shifted state, both are reachable; the pairs kept are those that look alike."""
    m, view = env.model, env.view
    step = env.scene.step
    rng = np.random.default_rng(seed)
    pairs: dict[tuple[ArmState, ArmState], None] = {}
    for _ in range(walks):
        k = int(rng.integers(1, 3))
        a_index = int(rng.integers(len(m.layouts)))
        lay = m.layouts[a_index]
        b_index = layout_of(env, (lay.object[0] + k * step, lay.object[1]), (lay.bin[0] + k * step, lay.bin[1]))
        if b_index is None:
            continue
        a, b = m.start_state_of(a_index), m.start_state_of(b_index)
        for _ in range(k):
            t = m.plan_step(b, 0)  # +x along the top face
            assert t is not None and not t.terminated
            b = t.state
        if b != shifted(env, a, k):
            continue
        forced = grasp_plan(env, a) if rng.random() < 0.5 else []
        for i in range(len(forced) + length):
            if view.observe(a) == view.observe(b):
                pairs[(a, b)] = None
            options = [(x, t) for x in range(m.n_actions) if (t := m.plan_step(a, x)) is not None and not t.terminated]
            if i < len(forced):
                x, t = forced[i], m.plan_step(a, forced[i])
                assert t is not None and not t.terminated
            else:
                x, t = options[int(rng.integers(len(options)))]
            u = m.plan_step(b, x)
            if u is None or u.terminated or u.state != shifted(env, t.state, k):
                break  # the twin walk leaves the shift (a face blocks one of them)
            a, b = t.state, u.state
    return list(pairs)


@dataclasses.dataclass
class Case:
    env: PickPlaceEnv
    pairs: list  # (state, state): distinct, reachable, one observation
    outcomes: dict  # (pair index, action) -> (transition, transition)


def build_case(env: PickPlaceEnv, walks: int, length: int = 40, cap: int = 700) -> Case:
    m = env.model
    pairs = twin_pairs(env, walks, length, seed=0)
    if len(pairs) > cap:
        pick = np.random.default_rng(1).choice(len(pairs), size=cap, replace=False)
        pairs = [pairs[i] for i in sorted(pick)]
    outcomes = {}
    for i, (a, b) in enumerate(pairs):
        for x in range(m.n_actions):
            ta, tb = m.plan_step(a, x), m.plan_step(b, x)
            if ta is None or tb is None:  # a contact: resolve it
                ta, tb = m.step(a, x), m.step(b, x)
            outcomes[(i, x)] = (ta, tb)
    return Case(env, pairs, outcomes)


@pytest.fixture(scope="module")
def wide_env() -> PickPlaceEnv:
    return PickPlaceEnv(wide())


@pytest.fixture(scope="module", params=["small_random", "wide"])
def case(request) -> Case:
    if request.param == "small_random":
        return build_case(PickPlaceEnv(SMALL), walks=600)
    return build_case(request.getfixturevalue("wide_env"), walks=400)


def gripper_cells(env: PickPlaceEnv) -> set[int]:
    """Every cell the gripper can be in: the start's, and every cell relative moves
    reach from it (the lattice's own move graph)."""
    lat = env.lattice
    seen = {env.model.start_state.gripper}
    queue = deque(seen)
    while queue:
        c = queue.popleft()
        for nxt in lat.move_targets(c):
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


# --- Markov claims ------------------------------------------------------------------------
def test_there_are_many_pairs_of_distinct_reachable_states_sharing_an_observation(case):
    env = case.env
    assert len(case.pairs) > 200
    kinds = {(a.place, a.engaged) for a, _ in case.pairs}
    assert {(Place.STANDING, False), (Place.STANDING, True), (Place.HELD, True)} <= kinds
    for a, b in case.pairs:
        assert a != b and env.encode(a) != env.encode(b)
        assert env.observe(env.encode(a)) == env.observe(env.encode(b))


def test_reward_and_termination_depend_only_on_the_observation(case):
    bad = [
        (case.pairs[i], x, [(t.rule.name, t.reward) for t in ts])
        for (i, x), ts in case.outcomes.items()
        if len({(t.reward, t.terminated, t.success) for t in ts}) > 1
    ]
    assert not bad, f"{len(bad)} (observation, action) pairs with different rewards, e.g. {bad[:2]}"


def knock_place(place: Place) -> Place:
    """Outside and toppled: the two outcomes of a knock (the documented exception)."""
    return Place.TOPPLED if place == Place.OUTSIDE else place


def test_the_next_observation_differs_only_in_edge_flags_after_a_step_along_the_axis_or_in_the_knock_outcome(case):
    """What must hold: the next
    observations of two states sharing one agree in every digit, except the edge
    flags of the axis just moved along, and outside vs toppled."""
    view = case.env.view
    bad = []
    for (i, x), ts in case.outcomes.items():
        masked = set()
        for t in ts:
            s = t.state._replace(place=knock_place(t.state.place)) if t.terminated else t.state
            d = list(view.digits(s))
            if x in X_MOVES:
                d[X_EDGES] = None
            if x in Y_MOVES:
                d[Y_EDGES] = None
            masked.add(tuple(d))
        if len(masked) > 1:
            bad.append((case.pairs[i], x))
    assert not bad, f"{len(bad)} differ beyond the edge flags, e.g. {bad[:2]}"


def describe_difference(case: Case) -> str | None:
    view, lat = case.env.view, case.env.lattice
    for (i, x), ts in case.outcomes.items():
        if len({case.env.observe(t.obs) for t in ts}) > 1:
            where = [(lat.cell_indices(s.gripper), s.place.value, lat.xy_indices(s.slot), s.bin, s.engaged) for s in case.pairs[i]]
            digits = [dict(zip(DIGITS, view.digits(t.state))) for t in ts]
            return f"states {where} (gripper ix,iy,iz; place; object xy; bin slot; engaged), action {lat.label(x)}: next {digits}"
    return None


def test_the_next_observation_is_not_markov_where_a_move_reaches_a_face(case):
    """The documented exception, shown to exist: the face flags say only whether the
    gripper is on a face now, so one step along x can bring one of two states that
    look alike onto a face and not the other."""
    found = describe_difference(case)
    assert found is not None


def test_the_rule_of_a_knock_can_differ_near_an_edge(wide_env):
    """(b) the documented exception exists: in two shifted layouts, the gripper beside
    the standing object at the grasp level, pushing it one step: for some such pairs
    with one observation the object lands beyond an edge in one (rule 1) and inside
    the space in the other (rule 2). Both states are reached from their starts."""
    env = wide_env
    m, lat, view, scene = env.model, env.lattice, env.view, env.scene
    (x0, x1), (y0, y1), _ = scene.ranges()
    nx, ny, nz = lat.shape
    found = []
    for lay in m.layouts:
        ox, oy = (lat.index_of(v, a) for a, v in enumerate(lay.object))
        for k in (1, 2):
            if layout_of(env, (lay.object[0] + k * scene.step, lay.object[1]), (lay.bin[0] + k * scene.step, lay.bin[1])) is None:
                continue
            for (dx, dy), push in (((1, 0), 1), ((-1, 0), 0), ((0, 1), 3), ((0, -1), 2)):
                gx, gy = ox + dx, oy + dy
                if not (0 <= gx < nx and 0 <= gy < ny):
                    continue
                a = m.start_state_of(lay.index)._replace(gripper=lat.cell(gx, gy, 1))
                b = shifted(env, a, k)
                if b is None or view.observe(a) != view.observe(b):
                    continue
                ta, tb = m.step(a, push), m.step(b, push)
                if ta.rule != tb.rule:
                    found.append((a, b, push, ta, tb))
    assert found, "no pair of states with one observation whose knock is decided by different rules"
    for a, b, push, ta, tb in found:
        assert {ta.rule.name, tb.rule.name} == {"invalid_state", "toppled"}
        assert (ta.reward, ta.terminated) == (tb.reward, tb.terminated) == (-10.0, True)
        for t in (ta, tb):
            ox, oy = t.object[:2]
            assert (not (x0 <= ox <= x1 and y0 <= oy <= y1)) == (t.rule.name == "invalid_state")
        # the one pushed out stood nearer the face it was pushed towards
        axis, sign, _ = RELATIVE_MOVES[push]

        def to_face(s):
            i = lat.xy_indices(s.slot)[axis]
            return lat.shape[axis] - 1 - i if sign > 0 else i

        out, kept = (a, b) if ta.rule.name == "invalid_state" else (b, a)
        assert to_face(out) < to_face(kept)
    # and some such pair is reached from its layouts' starts (along the top face, then down)
    assert any(walk_to(env, a) and walk_to(env, b) for a, b, *_ in found)
    KNOCKS.extend(found)


KNOCKS: list = []  # the pairs found above, for the next test


def test_a_knock_near_an_edge_ends_in_a_different_terminal_observation(wide_env):
    """The documented exception, shown to exist: outside and toppled are different
    terminal places, so their (terminal) observations differ; the reward does not."""
    if not KNOCKS:
        test_the_rule_of_a_knock_can_differ_near_an_edge(wide_env)
    assert any(wide_env.observe(ta.obs) != wide_env.observe(tb.obs) for _, _, _, ta, tb in KNOCKS)
    assert all(ta.reward == tb.reward and ta.terminated and tb.terminated for _, _, _, ta, tb in KNOCKS)


def walk_to(env: PickPlaceEnv, s: ArmState) -> bool:
    """Does the plain walk from ``s``'s layout start (along the top face above the
    gripper's xy, then straight down) reach ``s`` without a contact?"""
    m, lat = env.model, env.lattice
    k = next(lay.index for lay in m.layouts if m.start_state_of(lay.index) == s._replace(gripper=m.start_state.gripper))
    cur = m.start_state_of(k)
    gx, gy, gz = lat.cell_indices(s.gripper)
    sx, sy, sz = lat.cell_indices(cur.gripper)
    for x in [0 if gx > sx else 1] * abs(gx - sx) + [2 if gy > sy else 3] * abs(gy - sy) + [5] * (sz - gz):
        t = m.plan_step(cur, x)
        if t is None or t.terminated:
            return False
        cur = t.state
    return cur == s


# --- the observation itself ------------------------------------------------------------------
def test_observations_are_in_the_observation_space(case):
    env, view = case.env, case.env.view
    assert env.observation_space.n == view.n
    states = {s for pair in case.pairs for s in pair} | {t.state for ts in case.outcomes.values() for t in ts}
    terminal = [s._replace(place=p, slot=0, grasped=False) for s in list(states)[:5] for p in TERMINAL_PLACES]
    seen = set()
    for s in list(states) + terminal:
        obs = env.observe(env.encode(s))
        assert obs == view.observe(s)
        assert env.observation_space.contains(obs)
        digits = view.split(obs)
        assert all(0 <= d < r for d, r in zip(digits, view.radices))
        recomposed = 0
        for d, r in zip(digits, view.radices):
            recomposed = recomposed * r + d
        assert recomposed == obs
        assert isinstance(view.describe(obs), str)
        seen.add(obs)
    assert len(seen) < len(states)  # many states, fewer observations
    with pytest.raises(ValueError):
        view.split(view.n)


def test_reset_and_step_return_the_view_of_the_state(case):
    env = case.env
    rng_actions = [5] * 6 + [6, 4, 4, 4, 4, 0, 0, 0, 7]
    obs, info = env.reset(seed=1)
    assert obs == env.observe(env.encode(env.state)) == env.view.observe(env.state)
    for a in rng_actions:
        obs, _, terminated, _, _ = env.step(a)
        assert obs == env.view.observe(env.state)
        assert env.observation_space.contains(obs)
        if terminated:
            break


def test_a_layout_shifted_by_whole_steps_looks_the_same_unless_an_edge_flag_differs(wide_env):
    """Object and bin both shifted by k steps along x, the gripper shifted the same
    (wherever it can be, at two heights below the top plane): the observation is
    the same exactly when the same x/y moves are blocked (the view's edge flags)."""
    env = wide_env
    lat, m, view = env.lattice, env.model, env.view
    cells = gripper_cells(env)
    nx, ny, nz = lat.shape
    step = env.scene.step
    key = {(round(lay.object[0], 6), round(lay.object[1], 6), round(lay.bin[0], 6), round(lay.bin[1], 6)): lay.index for lay in m.layouts}
    same = differ = 0
    for lay in m.layouts:
        for k in (1, 2, 3):
            twin = key.get((round(lay.object[0] + k * step, 6), round(lay.object[1], 6), round(lay.bin[0] + k * step, 6), round(lay.bin[1], 6)))
            if twin is None:
                continue
            a, b = m.start_state_of(lay.index), m.start_state_of(twin)
            for ix in range(nx - k):
                for iy in range(ny):
                    for iz in (3, nz - 3):
                        sa = a._replace(gripper=lat.cell(ix, iy, iz))
                        sb = b._replace(gripper=lat.cell(ix + k, iy, iz))
                        if sa.gripper not in cells or sb.gripper not in cells:
                            continue
                        blocked_a = [lat.blocked(sa.gripper, mv) for mv in X_MOVES + Y_MOVES]
                        blocked_b = [lat.blocked(sb.gripper, mv) for mv in X_MOVES + Y_MOVES]
                        equal = view.observe(sa) == view.observe(sb)
                        assert equal == (blocked_a == blocked_b), (lay.index, twin, ix, iy, iz)
                        if equal:
                            same += 1
                            assert env.observe(env.encode(sa)) == env.observe(env.encode(sb))
                        else:
                            differ += 1
                            da, db = view.digits(sa), view.digits(sb)
                            assert [d for d in range(9) if da[d] != db[d]] == [X_EDGES]
    assert same > 100 and differ > 20


def test_the_bin_offset_is_the_bins_place_from_the_gripper(wide_env):
    """Two states differing only in the bin's slot look different; the bin digits
    follow the bin's position minus the gripper's, in steps."""
    env = wide_env
    lat, m, view = env.lattice, env.model, env.view
    s = m.start_state_of(0)._replace(gripper=lat.cell(3, 2, 4))
    step = env.scene.step
    for slot in range(1, len(m.bins)):
        a, b = view.digits(s._replace(bin=slot - 1)), view.digits(s._replace(bin=slot))
        moved = round((m.bins[slot][0] - m.bins[slot - 1][0]) / step)
        assert b[3] - a[3] == moved and b[4] == a[4]
        assert [d for d in range(9) if a[d] != b[d]] == [3]


# --- the held-out split ---------------------------------------------------------------------
@pytest.mark.parametrize("n", [2, 3, 10, 12, 60, 400])
@pytest.mark.parametrize("held_out", [0.1, 0.25, 0.5, 0.9])
def test_the_split_partitions_the_layouts(n, held_out):
    spec = dataclasses.replace(RANDOM, held_out=held_out, split_seed=11)
    training, held = held_out_split(spec, n)
    assert set(training) | set(held) == set(range(n)) and not set(training) & set(held)
    assert list(training) == sorted(training) and list(held) == sorted(held)
    assert len(held) == min(max(1, round(held_out * n)), n - 1)
    if 1 <= round(held_out * n) < n:
        assert len(held) == round(held_out * n)
    assert training  # never all held out
    assert held_out_split(spec, n) == (training, held)  # deterministic
    assert held_out_split(dataclasses.replace(RANDOM, held_out=held_out, split_seed=11), n) == (training, held)


def test_without_a_split_every_layout_trains():
    assert held_out_split(RANDOM, 7) == (tuple(range(7)), ())
    assert held_out_split(dataclasses.replace(RANDOM, held_out=0.5), 1) == ((0,), ())


def test_different_seeds_give_different_splits():
    splits = {held_out_split(dataclasses.replace(RANDOM, held_out=0.25, split_seed=seed), 60)[1] for seed in range(20)}
    assert len(splits) == 20


def test_held_out_needs_random_layouts():
    with pytest.raises(ValueError, match="held_out"):
        dataclasses.replace(SceneConfig(), layout=LayoutSpec(held_out=0.25))
    from uarm_tui.sim.factory import scene_from_mapping

    with pytest.raises(Exception, match="held_out"):
        scene_from_mapping({"layout": {"held_out": 0.25}})
    assert scene_from_mapping({"layout": {"object": "random", "held_out": 0.25}}).layout.held_out == 0.25


@pytest.fixture(scope="module")
def split_env() -> PickPlaceEnv:
    return PickPlaceEnv(dataclasses.replace(SMALL, layout=dataclasses.replace(RANDOM, held_out=0.25, split_seed=4)))


def test_the_env_uses_the_split(split_env):
    env = split_env
    n = len(env.layouts)
    assert (env.training_layouts, env.held_out_layouts) == held_out_split(env.scene.layout, n)
    assert len(env.held_out_layouts) == round(0.25 * n)
    other = held_out_split(dataclasses.replace(env.scene.layout, split_seed=5), n)
    assert other != (env.training_layouts, env.held_out_layouts)


def test_seeded_resets_draw_only_training_layouts_and_all_of_them(split_env):
    env = split_env
    drawn = set()
    for seed in range(400):
        obs, info = env.reset(seed=seed)
        assert env.layout in env.training_layouts, seed
        assert info["layout"]["index"] == env.layout
        assert obs == env.observe(env.layout_start_obs(env.layout))
        drawn.add(env.layout)
    assert drawn == set(env.training_layouts)
    env.reset(seed=3)
    first = env.layout
    assert env.reset(seed=3)[1]["layout"]["index"] == first  # reproducible
    draws = {env.reset()[1]["layout"]["index"] for _ in range(300)}  # unseeded resets too
    assert draws <= set(env.training_layouts) and len(draws) > 1


def test_options_pick_any_layout_held_out_included(split_env):
    env = split_env
    for k in env.held_out_layouts + env.training_layouts[:3]:
        obs, info = env.reset(options={"layout": k})
        assert env.layout == k and info["layout"]["index"] == k
        assert info["layout"]["object"] == env.layouts[k]["object"]
        assert obs == env.observe(env.layout_start_obs(k))
        assert env.step(5)[4]["layout"]["index"] == k
    with pytest.raises(ValueError):
        env.reset(options={"layout": len(env.layouts)})
