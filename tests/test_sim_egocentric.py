"""The egocentric observation (``[scene] observation = "egocentric"``) and the
held-out layout split (``[scene.layout] held_out``, ``split_seed``).

The view's module docstring claims it is Markov in the next observation, the
reward and the termination for every action, except that the *rule* of a move
that knocks the standing object (outside vs toppled) can differ between two
states with the same observation. Both halves are checked over every pair of
distinct reachable states that share an observation, in a small random scene
and in ``scenes/wide.toml`` with relative moves.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict, deque
from pathlib import Path

import pytest

from uarm_tui.sim.config import LayoutSpec, SceneConfig, load_scene
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.interface import TERMINAL_PLACES, Place
from uarm_tui.sim.lattice import RELATIVE_MOVES
from uarm_tui.sim.layouts import held_out_split

SCENES = Path(__file__).resolve().parent.parent / "scenes"
RANDOM = LayoutSpec(object="random", bin="random")
SMALL = dataclasses.replace(SceneConfig(), actions="relative", observation="egocentric", layout=RANDOM)
DIGITS = ("place", "object dx", "object dy", "bin dx", "bin dy", "height", "x edges", "y edges", "grip")
X_EDGES, Y_EDGES = DIGITS.index("x edges"), DIGITS.index("y edges")
X_MOVES, Y_MOVES = (0, 1), (2, 3)


def wide(**layout) -> SceneConfig:
    scene = dataclasses.replace(load_scene(SCENES / "wide.toml"), actions="relative", observation="egocentric")
    return dataclasses.replace(scene, layout=dataclasses.replace(scene.layout, **layout)) if layout else scene


def reachable(env: PickPlaceEnv, layouts) -> set:
    """Every non-terminal state reachable from the starts of ``layouts`` (every
    non-terminal transition is contact-free, so ``plan_step`` finds them all)."""
    m = env.model
    seen = {m.start_state_of(k) for k in layouts}
    queue = deque(seen)
    while queue:
        s = queue.popleft()
        for a in range(m.n_actions):
            t = m.plan_step(s, a)
            if t is not None and not t.terminated and t.state not in seen:
                seen.add(t.state)
                queue.append(t.state)
    return seen


@dataclasses.dataclass
class Case:
    env: PickPlaceEnv
    states: set
    groups: list  # lists of >= 2 distinct reachable states sharing one observation
    outcomes: dict  # (group index, action) -> transitions, one per state of the group


def build_case(scene: SceneConfig, bins=None) -> Case:
    env = PickPlaceEnv(scene)
    m = env.model
    layouts = [lay.index for lay in m.layouts if bins is None or lay.bin_slot in bins]
    states = reachable(env, layouts)
    by_obs = defaultdict(list)
    for s in states:
        by_obs[env.view.observe(s)].append(s)
    groups = [g for g in by_obs.values() if len(g) > 1]
    outcomes = {(i, a): [m.step(s, a) for s in g] for i, g in enumerate(groups) for a in range(m.n_actions)}
    return Case(env, states, groups, outcomes)


@pytest.fixture(scope="module", params=["small_random", "wide"])
def case(request) -> Case:
    if request.param == "small_random":
        return build_case(SMALL)
    # the wide scene's layouts with bins in slots 1 and 2 (one step apart): a third
    # of the layouts, which keeps the search to seconds and still pairs shifted layouts
    return build_case(wide(), bins=(1, 2))


@pytest.fixture(scope="module")
def wide_case() -> Case:
    return build_case(wide(), bins=(1, 2))


# --- Markov claims ------------------------------------------------------------------------
def test_there_are_many_pairs_of_distinct_states_sharing_an_observation(case):
    assert len(case.groups) > 200
    for g in case.groups:
        assert len(set(g)) == len(g)
        assert len({case.env.encode(s) for s in g}) == len(g)  # distinct states, one observation


def test_reward_and_termination_depend_only_on_the_observation(case):
    bad = [
        (case.groups[i], a, [(t.rule.name, t.reward) for t in ts])
        for (i, a), ts in case.outcomes.items()
        if len({(t.reward, t.terminated, t.success) for t in ts}) > 1
    ]
    assert not bad, f"{len(bad)} (observation, action) pairs with different rewards, e.g. {bad[:2]}"


def knock_place(place: Place) -> Place:
    """Outside and toppled: the two outcomes of a knock (the documented exception)."""
    return Place.TOPPLED if place == Place.OUTSIDE else place


def test_the_next_observation_differs_only_in_edge_flags_after_a_step_along_the_axis_or_in_the_knock_outcome(case):
    """What does hold (see the xfail below for what the docstring claims): the next
    observations of two states sharing one agree in every digit, except the edge
    flags of the axis just moved along, and outside vs toppled."""
    view = case.env.view
    bad = []
    for (i, a), ts in case.outcomes.items():
        masked = set()
        for t in ts:
            s = t.state._replace(place=knock_place(t.state.place)) if t.terminated else t.state
            d = list(view.digits(s))
            if a in X_MOVES:
                d[X_EDGES] = None
            if a in Y_MOVES:
                d[Y_EDGES] = None
            masked.add(tuple(d))
        if len(masked) > 1:
            bad.append((case.groups[i], a))
    assert not bad, f"{len(bad)} differ beyond the edge flags, e.g. {bad[:2]}"


def describe_difference(case: Case) -> str | None:
    view = case.env.view
    for (i, a), ts in case.outcomes.items():
        obs = {case.env.observe(t.obs) for t in ts}
        if len(obs) > 1:
            g = case.groups[i]
            lat = case.env.lattice
            where = [(lat.cell_indices(s.gripper), s.place.value, lat.xy_indices(s.slot), s.bin, s.engaged) for s in g]
            digits = [dict(zip(DIGITS, view.digits(t.state))) for t in ts]
            return f"states {where} (gripper ix,iy,iz; place; object xy; bin slot; engaged), action {lat.label(a)}: next {digits}"
    return None


@pytest.mark.xfail(
    strict=True,
    reason=(
        "egocentric.py's docstring claims the next observation is Markov; it is not: the edge flags "
        "say only whether the *next* step is blocked, so after a step along x two states with one "
        "observation (e.g. gripper 3 vs 2 steps from the +x edge) get different x edge flags; and "
        "outside vs toppled are different terminal places, hence different observations"
    ),
)
def test_docstring_claim_the_next_observation_depends_only_on_the_observation(case):
    found = describe_difference(case)
    assert found is None, found


def test_the_rule_of_a_knock_can_differ_near_an_edge(wide_case):
    """(b) the documented exception exists: two states with one observation whose
    move knocks the object, beyond an edge in one, inside the space in the other."""
    case = wide_case
    lat, scene = case.env.lattice, case.env.scene
    (x0, x1), (y0, y1), _ = scene.ranges()
    found = []
    for (i, a), ts in case.outcomes.items():
        rules = {t.rule.name for t in ts}
        if len(rules) > 1:
            assert rules == {"invalid_state", "toppled"}, (case.groups[i], a, rules)  # the only exception
            assert {(t.reward, t.terminated) for t in ts} == {(-10.0, True)}
            found.append((case.groups[i], a, ts))
    assert found, "no pair of states with one observation whose knock is decided by different rules"
    for group, a, ts in found:
        assert lat.is_move(a)
        for s, t in zip(group, ts):
            ox, oy = t.object[:2]
            out = not (x0 <= ox <= x1 and y0 <= oy <= y1)
            assert out == (t.rule.name == "invalid_state")
            assert s.place == Place.STANDING  # a knock of the standing object
        # the one pushed out stood nearer the edge it was pushed across
        axis, sign, _ = RELATIVE_MOVES[a]
        n = lat.shape[axis]

        def to_edge(s):
            i = lat.xy_indices(s.slot)[axis]
            return n - 1 - i if sign > 0 else i

        outside = [to_edge(s) for s, t in zip(group, ts) if t.rule.name == "invalid_state"]
        inside = [to_edge(s) for s, t in zip(group, ts) if t.rule.name == "toppled"]
        assert max(outside) < min(inside)


# --- the observation itself ------------------------------------------------------------------
def test_observations_are_in_the_observation_space(case):
    env, view = case.env, case.env.view
    assert env.observation_space.n == view.n
    terminal = [s._replace(place=p, slot=0, grasped=False) for s in list(case.states)[:5] for p in TERMINAL_PLACES]
    seen = set()
    for s in list(case.states) + terminal:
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
    assert len(seen) < len(case.states)  # many states, fewer observations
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


def test_a_layout_shifted_by_whole_steps_looks_the_same_unless_an_edge_flag_differs():
    """Object and bin both shifted by k steps along x, the gripper shifted the same:
    the observation is the same exactly when the same x/y moves are blocked (the
    view's edge flags), at every height where x/y moves are possible."""
    env = PickPlaceEnv(wide())
    lat, m, view = env.lattice, env.model, env.view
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


def test_the_bin_offset_is_the_bins_place_from_the_gripper():
    """Two states differing only in the bin's slot look different; the bin digits
    follow the bin's position minus the gripper's, in steps."""
    env = PickPlaceEnv(wide())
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
    from uarm_tui.sim.config import scene_from_mapping

    with pytest.raises(Exception, match="held_out"):
        scene_from_mapping({"layout": {"held_out": 0.25}})
    assert scene_from_mapping({"layout": {"object": "random", "held_out": 0.25}}).layout.held_out == 0.25


@pytest.fixture(scope="module")
def split_env() -> PickPlaceEnv:
    return PickPlaceEnv(wide(held_out=0.25, split_seed=4))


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
    for seed in range(1500):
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
