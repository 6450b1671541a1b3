"""Relative moves (``[scene] actions = "relative"``): one lattice step along an axis.

What each action does from scripted poses (blocked moves included), every reward
rule reached with relative moves, the Markov property in absolute mode, the
Gymnasium checker in every mode, the A* bound (admissible and consistent, against
exhaustive search), the solver on ``scenes/fine.toml`` and the solvability of
every layout of a random relative scene.

Expected outcomes are derived here from the specification (docs/simulator.md,
"Large spaces": a relative move may end at any lattice point above the floor
level, the faces of the active space included; one that would leave the lattice
or put the tip on the floor is blocked), the lattice in metres and the reward
table, not read back from the code under test.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from test_learn_solver import distances_to_success

from uarm_tui.learn.solver import exhaustive_shortest, solve
from uarm_tui.sim.config import LayoutSpec, SceneConfig
from uarm_tui.sim.factory import load_scene
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.interface import Place
from uarm_tui.sim.lattice import RELATIVE_MOVES
from uarm_tui.sim.layouts import fits_in_opening
from uarm_tui.sim.model import SceneModel
from uarm_tui.sim.rules import RULE_BY_NUMBER, RULES
from uarm_tui.sim.state import ArmState

SCENES = Path(__file__).resolve().parent.parent / "scenes"
RELATIVE = dataclasses.replace(SceneConfig(), actions="relative")
RANDOM = LayoutSpec(object="random", bin="random")
SMALL_RANDOM = dataclasses.replace(RELATIVE, layout=RANDOM)

# the brief's action list: (axis, direction, label) for actions 0..5
SPEC_MOVES = ((0, 1, "+x"), (0, -1, "-x"), (1, 1, "+y"), (1, -1, "-y"), (2, 1, "up"), (2, -1, "down"))
ENGAGE, DISENGAGE = 6, 7
UP, DOWN = 4, 5


# --- helpers: the specification, independently of the code -------------------------
def shape_of(scene: SceneConfig) -> tuple[int, int, int]:
    return tuple(int(round((hi - lo) / scene.step)) + 1 for lo, hi in scene.ranges())  # type: ignore[return-value]


def metres(scene: SceneConfig, idx: tuple[int, int, int]) -> tuple[float, float, float]:
    return tuple(round(lo + i * scene.step, 10) for i, (lo, _) in zip(idx, scene.ranges()))  # type: ignore[return-value]


def may_end_at(scene: SceneConfig, idx: tuple[int, int, int]) -> bool:
    """Where a relative move may end: any lattice point above the floor level.
    (Before commit e2f1a2d only the interior points, 0 < i < n - 1 on every axis.)"""
    (nx, ny, nz), (ix, iy, iz) = shape_of(scene), idx
    return 0 <= ix < nx and 0 <= iy < ny and 0 < iz < nz


def spec_end(scene: SceneConfig, idx: tuple[int, int, int], action: int) -> tuple[int, int, int]:
    """Where a relative move ends: one step along its axis, or where it is (blocked)."""
    axis, sign, _ = SPEC_MOVES[action]
    end = list(idx)
    end[axis] += sign
    return tuple(end) if may_end_at(scene, tuple(end)) else idx  # type: ignore[return-value]


def state_at(env: PickPlaceEnv, idx: tuple[int, int, int], engaged: bool = False, held: bool = False) -> ArmState:
    """Layout 0 with the gripper at lattice indices ``idx`` (object standing at home,
    or held one level below the tip)."""
    s = env.model.start_state._replace(gripper=env.lattice.cell(*idx), engaged=engaged)
    if held:
        s = s._replace(engaged=True, place=Place.HELD, slot=1, grasped=True)
    return s


def step_from(env: PickPlaceEnv, s: ArmState, action: int) -> tuple:
    """``env.step(action)`` in a fresh episode put in state ``s``."""
    env.reset(seed=0)
    env.state = s
    return env.step(action)


def reachable(env: PickPlaceEnv, layouts=None):
    """Every non-terminal state reachable from the start(s) with its BFS parent
    (state, action), and every transition out of them, {(state, action): outcome},
    where the outcome is ``None`` for a move that ends in a contact (always a
    failure: ``plan_step`` does not resolve it, which keeps the search fast)."""
    m = env.model
    starts = [m.start_state_of(k) for k in (layouts if layouts is not None else range(len(env.layouts)))]
    parent: dict[ArmState, tuple | None] = {s: None for s in starts}
    edges = {}
    queue = deque(parent)
    while queue:
        s = queue.popleft()
        for a in range(m.n_actions):
            t = m.plan_step(s, a)
            edges[(s, a)] = t
            if t is not None and not t.terminated and t.state not in parent:
                parent[t.state] = (s, a)
                queue.append(t.state)
    return parent, edges


def history(parent, s: ArmState) -> list[int]:
    out = []
    while parent[s] is not None:
        s, a = parent[s]
        out.append(a)
    return out[::-1]


def distances(parent, edges) -> dict[ArmState, int]:
    """The exact least number of actions to success from each reachable state
    (backward BFS over the transition graph; unsolvable states are absent)."""
    succ: dict[ArmState, set[ArmState]] = {s: set() for s in parent}
    wins: dict[ArmState, bool] = {s: False for s in parent}
    for (s, _), t in edges.items():
        if t is None:
            continue
        if t.success:
            wins[s] = True
        elif not t.terminated:
            succ[s].add(t.state)
    return distances_to_success(succ, wins)


@pytest.fixture(scope="module")
def env() -> PickPlaceEnv:
    return PickPlaceEnv(RELATIVE)


@pytest.fixture(scope="module")
def graph(env):
    return reachable(env)


# --- the action set ------------------------------------------------------------
def test_the_relative_action_set_is_eight_actions():
    assert RELATIVE_MOVES == SPEC_MOVES
    env = PickPlaceEnv(RELATIVE)
    assert env.action_space.n == 8
    assert [env.action_label(a) for a in range(8)] == [f"move {m[2]}" for m in SPEC_MOVES] + ["engage", "disengage"]
    assert PickPlaceEnv().action_space.n == 62  # the lattice set is unchanged


def test_from_the_start_on_the_top_face(env):
    """The start is on the top face: "up" is blocked (it would leave the lattice),
    every other move goes one step, along the face or down."""
    scene = env.scene
    start_idx = (1, 1, shape_of(scene)[2] - 1)
    start = metres(scene, start_idx)
    assert tuple(scene.start) == start
    obs0, info0 = env.reset(seed=0)
    assert info0["gripper"] == start
    for a in range(6):
        env.reset(seed=0)
        obs, reward, terminated, truncated, info = env.step(a)
        axis, sign, _ = SPEC_MOVES[a]
        expected = list(start_idx)
        if a != UP:
            expected[axis] += sign
        assert info["state"]["gripper_cell"] == tuple(expected), env.action_label(a)
        assert info["gripper"] == metres(scene, tuple(expected))
        assert (reward, terminated, truncated, info["rule"]) == (-1.0, False, False, 8)
        assert (obs == obs0) == (a == UP)
        if a == UP:
            assert info["path"] == ()  # blocked: no physics
        else:
            assert info["path"][0] == start and info["path"][-1] == info["gripper"]
    env.reset(seed=0)
    _, reward, _, _, info = env.step(ENGAGE)  # not around the object: engaged and empty
    assert (reward, info["rule_name"], info["gripper"]) == (-3.0, "engaged_empty", start)
    _, reward, _, _, info = env.step(DISENGAGE)
    assert (reward, info["rule_name"], info["state"]["engaged"]) == (-1.0, "default", False)


@pytest.mark.parametrize("grip", ["open", "engaged", "holding"])
def test_every_move_from_every_pose_above_the_rim(env, grip):
    """Every lattice pose high above the object and the bin (the middle, each face
    and edge of the space, on the three highest levels; holding, the two highest,
    where the held object's base clears the rim) and every move: the gripper ends one step along
    the move's axis, or stays (blocked) when that would leave the lattice; the
    reward is a contact-free move's."""
    scene = env.scene
    nx, ny, nz = shape_of(scene)
    levels = (nz - 2, nz - 1) if grip == "holding" else (nz - 3, nz - 2, nz - 1)
    blocked_seen = set()
    for ix in range(nx):
        for iy in range(ny):
            for iz in levels:
                s = state_at(env, (ix, iy, iz), engaged=grip != "open", held=grip == "holding")
                for a in range(6):
                    end = spec_end(scene, (ix, iy, iz), a)
                    t = env.transition(env.encode(s), a)
                    where = (ix, iy, iz, env.action_label(a))
                    assert env.lattice.cell_indices(t.state.gripper) == end, where
                    assert t.state == s._replace(gripper=env.lattice.cell(*end)), where
                    assert t.reward == (-3.0 if grip == "engaged" else -1.0), where
                    assert t.rule.number == (4 if grip == "engaged" else 8), where
                    assert not t.terminated
                    if end == (ix, iy, iz):
                        blocked_seen.add(SPEC_MOVES[a][2])
                        assert t.path == ()
                    else:
                        assert t.path[0] == metres(scene, (ix, iy, iz)) and t.path[-1] == metres(scene, end)
    # each face blocks the move off it; nothing here is on the floor level
    assert blocked_seen == {"+x", "-x", "+y", "-y", "up"}


def test_env_step_reports_the_move_in_metres(env):
    """Through ``env.step``: info gripper, decoded state and the observation agree."""
    for idx, a in [((3, 1, 5), 0), ((3, 1, 5), 1), ((3, 1, 5), 2), ((3, 2, 5), 2), ((3, 3, 5), 2), ((3, 1, 5), 3),
                   ((3, 0, 5), 3), ((3, 1, 5), 4), ((3, 1, 7), 4), ((3, 1, 5), 5), ((6, 2, 6), 0), ((0, 1, 6), 1)]:
        end = spec_end(env.scene, idx, a)
        obs, reward, terminated, _, info = step_from(env, state_at(env, idx), a)
        assert info["gripper"] == metres(env.scene, end)
        assert info["state"]["gripper_cell"] == end
        assert env.lattice.cell_indices(env.decode(obs).gripper) == end
        assert (reward, terminated) == (-1.0, False)


def test_the_scripted_optimum_down_grasp_lift_carry_release(env):
    """Down the object's column to the grasp pose, the floor blocks the next "down",
    engage (+5), lift until the object's base clears the rim, carry over the
    opening, release (+10): what the physics says, step by step."""
    scene = env.scene
    env.reset(seed=0)
    top = shape_of(scene)[2] - 1
    for iz in range(top - 1, 0, -1):
        _, reward, _, _, info = env.step(DOWN)
        assert (reward, info["state"]["gripper_cell"]) == (-1.0, (1, 1, iz))
    _, reward, _, _, info = env.step(DOWN)  # the tip would touch the floor: blocked, no physics
    assert (reward, info["state"]["gripper_cell"], info["path"], info["rule"]) == (-1.0, (1, 1, 1), (), 8)
    _, reward, _, _, info = env.step(ENGAGE)
    assert (reward, info["rule_name"], info["state"]["object"]) == (5.0, "first_grasp", "held")
    rim = int(round(scene.bin.height / scene.step))
    for _ in range(rim):  # base from level 0 to the rim's level
        env.step(UP)
    assert env.state.holding
    ix = 1
    while not fits_in_opening(scene, *metres(scene, (ix, 1, 0))[:2]):
        _, reward, terminated, _, info = env.step(0)  # +x
        ix += 1
        assert (reward, terminated, info["state"]["gripper_cell"]) == (-1.0, False, (ix, 1, 1 + rim))
    _, reward, terminated, _, info = env.step(DISENGAGE)
    assert (reward, terminated, info["is_success"], info["rule_name"]) == (10.0, True, True, "in_bin")


# --- every reward rule ---------------------------------------------------------------
def first_sequences(env: PickPlaceEnv, parent, edges) -> dict[int, list[int]]:
    """For each rule, the first action sequence (breadth-first) whose last action it
    decides. A contact is resolved (``model.step``) only until rules 1, 2 and 3 are found."""
    out: dict[int, list[int]] = {}
    for (s, a), t in edges.items():
        if t is None:
            if {1, 2, 3} <= set(out):
                continue
            t = env.model.step(s, a)
        seq = history(parent, s) + [a]
        if t.rule.number not in out or len(seq) < len(out[t.rule.number]):
            out[t.rule.number] = seq
    return out


@pytest.fixture(scope="module")
def rule_sequences(env, graph):
    return first_sequences(env, *graph)


def inside(scene: SceneConfig, x: float, y: float) -> bool:
    (x0, x1), (y0, y1), _ = scene.ranges()
    return x0 <= x <= x1 and y0 <= y <= y1


@pytest.mark.parametrize("number", [r.number for r in RULES])
def test_every_rule_is_reachable_with_relative_moves(env, rule_sequences, number):
    """Found by searching the model, replayed through a fresh uncached environment;
    the physical facts behind each rule are checked in metres."""
    seqs = rule_sequences
    assert number in seqs, f"rule {number} ({RULE_BY_NUMBER[number].name}) is never reached"
    play = PickPlaceEnv(RELATIVE, cache=False)
    play.reset(seed=0)
    for a in seqs[number][:-1]:
        *_, terminated, _, _ = play.step(a)
        assert not terminated
    before = play.state
    _, reward, terminated, truncated, info = play.step(seqs[number][-1])
    rule = RULE_BY_NUMBER[number]
    assert (info["rule"], reward, terminated, info["is_success"], truncated) == (number, rule.reward, rule.ends, rule.success, False)
    home_bin = (env.scene.bin.x, env.scene.bin.y, 0.0)
    if number == 1:
        assert not inside(env.scene, *info["object"][:2])
    if number == 2:
        assert inside(env.scene, *info["object"][:2]) and info["state"]["object"] == "toppled"
    if number == 3:  # pushed, or pressed where it stands (the fingers came down on a wall)
        x, y, z = info["path"][-1]
        b = env.scene.bin
        gap = math.hypot(max(abs(x - b.x) - b.half_width, 0.0), max(abs(y - b.y) - b.half_depth, 0.0))
        pressed = gap < env.scene.gripper.radius and z < b.height
        assert pressed or not np.allclose(info["bin"], home_bin, atol=1e-6)
    if number == 4:
        assert info["state"]["engaged"] and info["state"]["object"] != "held"
    if number == 5:
        assert before.holding and info["state"]["object"] == "standing"
        assert info["object"][:2] == info["gripper"][:2] and not fits_in_opening(env.scene, *info["gripper"][:2])
    if number == 6:
        assert info["state"]["object"] == "held" and not before.grasped
    if number == 7:
        assert fits_in_opening(env.scene, *info["object"][:2]) and info["bin"] == home_bin


# --- Markov in absolute mode -------------------------------------------------------------
def outcome(step: tuple) -> tuple:
    obs, reward, terminated, _, info = step
    return obs, reward, terminated, info["rule"], info["gripper"], info["object"], info["bin"], info["path"]


def test_the_same_state_and_action_give_the_same_outcome_whatever_the_history(env, graph):
    """An uncached environment (fresh physics every step, its reusable Pymunk spaces
    carrying whatever earlier episodes left) plays seeded random episodes; every
    step matches the outcome the breadth-first search found for that state (a
    contact there, always a failure, resolved now in the cached model)."""
    _, edges = graph
    play = PickPlaceEnv(RELATIVE, cache=False)
    rng = np.random.default_rng(7)
    checked = 0
    for episode in range(100):
        play.reset(seed=episode)
        for _ in range(30):
            s = play.state
            a = int(rng.integers(8))
            step = play.step(a)
            t = edges[(s, a)]
            if t is None:
                assert step[2] and not step[4]["is_success"]
                t = env.model.step(s, a)
            assert outcome(step) == (t.obs, t.reward, t.terminated, t.rule.number, t.info["gripper"], t.object, t.bin, t.path)
            checked += 1
            if step[2]:
                break
    assert checked > 800


def test_cache_on_equals_cache_off(env, graph):
    """A sample of the reachable transitions (contacts included), simulated again by
    an uncached model, equal the cached ones field for field."""
    _, edges = graph
    fresh = SceneModel(RELATIVE, cache=False)
    keys = list(edges)
    rng = np.random.default_rng(11)
    contacts = [k for k in keys if edges[k] is None]
    sample = [keys[i] for i in rng.choice(len(keys), size=3000, replace=False)] + [contacts[i] for i in rng.choice(len(contacts), size=60, replace=False)]
    for s, a in sample:
        assert fresh.step(s, a) == env.model.step(s, a), (s, a)
    assert fresh.cache_size == 0


def test_two_histories_into_one_state_continue_alike(env, graph):
    """Reach states by their shortest history and by one with a detour (engage then
    disengage at the start, which leaves the state unchanged); every action then
    gives the same outcome in uncached environments."""
    parent, _ = graph
    states = [s for s in parent if parent[s] is not None]
    rng = np.random.default_rng(3)
    picked = [states[i] for i in rng.choice(len(states), size=20, replace=False)]
    a_env, b_env = PickPlaceEnv(RELATIVE, cache=False), PickPlaceEnv(RELATIVE, cache=False)
    for s in picked:
        short = history(parent, s)
        for a in range(8):
            results = []
            for e, seq in ((a_env, short), (b_env, [ENGAGE, DISENGAGE] + short)):
                e.reset(seed=0)
                steps = [e.step(x) for x in seq]
                assert e.state == s and not any(st[2] for st in steps)
                results.append(outcome(e.step(a)))
            assert results[0] == results[1], (s, a)


# --- the Gymnasium checker in every mode -------------------------------------------------
LAYOUT_MODES = {
    "fixed": LayoutSpec(),
    "random": RANDOM,
    "held_out": dataclasses.replace(RANDOM, held_out=0.25, split_seed=1),
}


@pytest.mark.parametrize("layout", list(LAYOUT_MODES))
@pytest.mark.parametrize("observation", ["absolute", "egocentric"])
@pytest.mark.parametrize("actions", ["lattice", "relative"])
def test_check_env_in_every_mode(actions, observation, layout):
    scene = dataclasses.replace(SceneConfig(), actions=actions, observation=observation, layout=LAYOUT_MODES[layout])
    env = PickPlaceEnv(scene)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert all("not having a spec" in str(w.message) for w in caught), [str(w.message) for w in caught]
    assert env.action_space.n == (8 if actions == "relative" else 62)
    obs, _ = env.reset(seed=5)
    assert env.observation_space.contains(obs)
    if layout == "held_out":
        assert env.held_out_layouts and env.layout in env.training_layouts


# --- the A* bound -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bound_case(env, graph):
    return env, graph, distances(*graph)


def test_the_relative_lower_bound_is_admissible(bound_case):
    env, (parent, _), dist = bound_case
    assert len(dist) > 300  # many reachable states can still succeed
    over = {s: (env.model.lower_bound(s), d) for s, d in dist.items() if env.model.lower_bound(s) > d}
    assert not over, f"{len(over)} states bounded above their true distance, e.g. {next(iter(over.items()))}"
    tight = sum(env.model.lower_bound(s) == d for s, d in dist.items())
    assert tight > len(dist) // 4  # informative, not trivially small
    for k in range(len(env.layouts)):  # the bound at each start is the true least number of actions
        s = env.model.start_state_of(k)
        assert 0 < env.model.lower_bound(s) <= dist[s]
    # the environment's cached version says the same
    for s in list(dist)[:200]:
        assert env.lower_bound(env.encode(s)) == env.model.lower_bound(s)


def test_the_relative_lower_bound_is_consistent(bound_case):
    env, (_, edges), _ = bound_case
    h = env.model.lower_bound
    bad = []
    for (s, a), t in edges.items():
        if t is None:  # a contact: a failure
            continue
        if t.success:
            ok = h(s) <= 1
        elif t.terminated:
            continue
        else:
            ok = h(s) <= 1 + h(t.state)
        if not ok:
            bad.append((s, a, h(s), None if t.terminated else h(t.state)))
    assert not bad, f"{len(bad)} inconsistent transitions, e.g. {bad[:3]}"


def test_the_solver_agrees_with_exhaustive_search_on_relative_moves(bound_case):
    e, (parent, _), dist = bound_case
    opt = solve(e)
    depth, best = exhaustive_shortest(e, opt.least_actions + 1)
    assert opt.least_actions == depth == dist[e.model.start_state]
    assert opt.shortest_return == best


# --- the fine scene -------------------------------------------------------------------------
def test_the_fine_scene_is_solved_and_its_plan_replays():
    scene = load_scene(SCENES / "fine.toml")
    assert scene.step == 0.01 and scene.actions == "relative"
    env = PickPlaceEnv(scene)
    assert env.lattice.shape == (13, 7, 15)
    opt = solve(env)
    assert opt.least_actions >= env.lower_bound(env.start_obs) > 0
    assert opt.best_return >= opt.shortest_return
    env.reset(seed=0)
    total, steps = 0.0, []
    for a in opt.actions:
        steps.append(env.step(a))
        total += steps[-1][1]
    assert all(not s[2] and not s[3] for s in steps[:-1])
    _, _, terminated, truncated, info = steps[-1]
    assert terminated and info["is_success"] and not truncated
    assert [s[1] for s in steps] == list(opt.rewards)
    assert math.isclose(total, opt.shortest_return)
    # a straight-line count of the lattice steps a plan needs: down to the grasp
    # level, the lift over the rim, and over the nearest drop point
    nz = env.lattice.shape[2]
    rim = int(round(scene.bin.height / scene.step))
    assert opt.least_actions >= (nz - 2) + 1 + rim + 1


# --- witness / solvable layouts ------------------------------------------------------------
def test_every_layout_of_a_random_relative_scene_can_succeed():
    env = PickPlaceEnv(SMALL_RANDOM)
    assert len(env.layouts) > 4
    for k in range(len(env.layouts)):
        opt = solve(env, layout=k)
        obs, info = env.reset(options={"layout": k})
        assert info["layout"]["index"] == k and obs == env.layout_start_obs(k)
        for a in opt.actions:
            _, _, terminated, _, info = env.step(a)
        assert terminated and info["is_success"], k
        assert opt.least_actions <= env.scene.max_actions
