"""Issue 33's continuous layouts, each against a reference written here.

* The draw: seeded, inside ranges worked out by hand from the scene's numbers,
  every drawn pair one an episode can succeed in (geometry here; and for a
  sample, a plain breadth-first search finds the success); refusals of a bad
  ``reset(options=...)`` naming the problem.
* Markov over sampled continuous states: every step of random episodes in drawn
  layouts recomputed from its state alone, in a fresh model with the cache off,
  and the same (layout, state, action) reached by other paths giving the same
  outcome; the check sample's transitions equal a drawn episode's of the same
  layout.
* The solver's optimum on sampled layouts against a plain breadth-first search
  over ``env.plan_transition`` (no heuristic, no code of the solver's).
* The refusals: a table learner, and the config checks of uniform scenes, each
  one line naming the key, exit status 2.

The physics of the grasp window and the missed-contact check are in
``test_sim_uniform_physics.py``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli_helpers import cli
from test_sim_properties import bits, transition_bits

from uarm_tui.learn.solver import solve_layouts
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.factory import sampled_env, scene_from_mapping
from uarm_tui.sim.features import FeatureView
from uarm_tui.sim.interface import FEATURE_NAMES
from uarm_tui.sim.model import SceneModel
from uarm_tui.sim.uniform import draw_layout, one_layout, sample_layouts, uniform_ranges

ROOT = Path(__file__).parents[1]
TABLE = tomllib.loads((ROOT / "scenes" / "anywhere.toml").read_text())["scene"]
ANY = scene_from_mapping(TABLE)
# lattice moves on a smaller space (fewer actions: the search below stays quick)
LATTICE = scene_from_mapping({
    **TABLE, "actions": "lattice", "x_range": [-0.34, -0.20], "z_range": [0.0, 0.12], "start": [-0.30, -0.10, 0.12],
    "bin": {"x": -0.23, "y": -0.10},
})
SCENES = {"anywhere": ANY, "lattice moves": LATTICE}
EPS = 1e-9


# --- the scene's numbers, by hand ------------------------------------------------------
def lattice_xs(lo: float, hi: float, step: float) -> list[float]:
    return [lo + k * step for k in range(int(round((hi - lo) / step)) + 1)]


def reachable_xy(scene: SceneConfig) -> list[tuple[float, float]]:
    """Lattice xy the gripper stands over: all with relative moves, the interior with lattice moves."""
    xs, ys = lattice_xs(*scene.x_range, scene.step), lattice_xs(*scene.y_range, scene.step)
    if not scene.relative:
        xs, ys = xs[1:-1], ys[1:-1]
    return [(x, y) for x in xs for y in ys]


def hand_ranges(scene: SceneConfig):
    """The object: centre within the lattice box the gripper reaches, footprint inside
    the space; the bin: wholly inside the space."""
    (x0, x1), (y0, y1) = scene.x_range, scene.y_range
    r, b = scene.object.radius, scene.bin
    pts = reachable_xy(scene)
    lx0, lx1 = min(p[0] for p in pts), max(p[0] for p in pts)
    ly0, ly1 = min(p[1] for p in pts), max(p[1] for p in pts)
    obj = ((max(lx0, x0 + r), min(lx1, x1 - r)), (max(ly0, y0 + r), min(ly1, y1 - r)))
    bins = ((x0 + b.half_width, x1 - b.half_width), (y0 + b.half_depth, y1 - b.half_depth))
    return obj, bins


def outline_distance(scene: SceneConfig, p, bin_xy) -> float:
    b = scene.bin
    return math.hypot(max(abs(p[0] - bin_xy[0]) - b.half_width, 0.0), max(abs(p[1] - bin_xy[1]) - b.half_depth, 0.0))


def inside(box, p) -> bool:
    (x0, x1), (y0, y1) = box
    return x0 - EPS <= p[0] <= x1 + EPS and y0 - EPS <= p[1] <= y1 + EPS


def can_succeed_by_geometry(scene: SceneConfig, obj, bin_xy) -> bool:
    """What a successful episode needs, in plane geometry: the object stands clear
    of the bin; some lattice xy within capture of it (where the fingers come down
    around it) has the fingers and the object centred there clear of the bin's
    outline; some lattice xy holds the object wholly inside the opening."""
    g, o, b = scene.gripper, scene.object, scene.bin
    if outline_distance(scene, obj, bin_xy) <= o.radius:
        return False
    pts = reachable_xy(scene)
    grasps = [p for p in pts if math.dist(p, obj) <= g.capture + EPS]
    if not any(outline_distance(scene, p, bin_xy) > max(g.radius, o.radius) for p in grasps):
        return False
    ix, iy = b.half_width - b.wall - o.radius, b.half_depth - b.wall - o.radius
    return any(abs(p[0] - bin_xy[0]) < ix and abs(p[1] - bin_xy[1]) < iy for p in pts)


# --- 1. the draw ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(SCENES))
def test_the_ranges_are_the_scenes_geometry(name):
    scene = SCENES[name]
    for got, want in zip(uniform_ranges(scene), hand_ranges(scene)):
        assert np.allclose(got, want, atol=1e-12, rtol=0), (got, want)
    if name == "anywhere":  # the numbers, once, by hand: space x -0.34..-0.18, y -0.14..-0.06
        assert np.allclose(uniform_ranges(scene), (((-0.333, -0.187), (-0.133, -0.067)), ((-0.315, -0.205), (-0.115, -0.085))))


@pytest.mark.parametrize("name", sorted(SCENES))
def test_draws_are_seeded_inside_their_ranges_and_can_succeed(name):
    scene = SCENES[name]
    a = sample_layouts.__wrapped__(scene, 300, 4)
    again = sample_layouts.__wrapped__(scene, 300, 4)  # not the cached one
    other = sample_layouts.__wrapped__(scene, 300, 5)
    assert a == again
    pairs = [(lay.object, lay.bin) for lay in a.layouts]
    assert len(set(pairs)) == 300 and not set(pairs) & {(lay.object, lay.bin) for lay in other.layouts}
    assert [lay.bin_slot for lay in a.layouts] == list(range(300)) and a.bins == tuple(b for _, b in pairs)
    obj_box, bin_box = hand_ranges(scene)
    for o, b in pairs:
        assert inside(obj_box, o) and inside(bin_box, b), (o, b)
        assert can_succeed_by_geometry(scene, o, b), (o, b)
        assert all(round(v, 6) == v for v in (*o, *b))  # a micrometre
    # the draws spread over the whole range: every quarter of each range is met
    for box, points in ((obj_box, [o for o, _ in pairs]), (bin_box, [b for _, b in pairs])):
        for axis in (0, 1):
            lo, hi = box[axis]
            quarters = {min(3, int(4 * (p[axis] - lo) / (hi - lo))) for p in points}
            assert quarters == {0, 1, 2, 3}


def test_a_draw_is_the_generators_own():
    """``draw_layout`` takes its randomness from the generator it is handed."""
    first = [draw_layout(ANY, np.random.default_rng(9)) for _ in range(3)]
    assert first[0] == first[1] == first[2]
    assert draw_layout(ANY, np.random.default_rng(10)) != first[0]


def test_reset_draws_a_new_layout_per_seed_and_the_same_for_the_same_seed():
    env, other = PickPlaceEnv(ANY), PickPlaceEnv(ANY)
    seen = []
    for seed in range(20):
        _, info = env.reset(seed=seed)
        lay = info["layout"]
        assert lay["index"] == -1
        assert info["object"][:2] == lay["object"] and info["bin"][:2] == lay["bin"]
        assert can_succeed_by_geometry(ANY, lay["object"], lay["bin"])
        seen.append((lay["object"], lay["bin"]))
        other.reset()  # another history before the same seed
        assert other.reset(seed=seed)[1]["layout"] == lay
    assert len(set(seen)) == 20
    env.reset(seed=3)
    after = [env.reset()[1]["layout"]["object"] for _ in range(5)]  # the next episodes draw on
    assert len(set(after)) == 5 and seen[3][0] not in after
    assert seen[3][0] not in {lay["object"] for lay in env.layouts}  # not the check sample's


def test_reset_plays_the_given_layout():
    env = PickPlaceEnv(ANY)
    _, info = env.reset(options={"object": (-0.2713, -0.0912), "bin": (-0.205, -0.1)})
    assert info["layout"] == {"index": -1, "object": (-0.2713, -0.0912), "bin": (-0.205, -0.1)}
    assert info["object"] == (-0.2713, -0.0912, 0.0)


@pytest.mark.parametrize(
    "options, words",
    [
        ({"object": (-0.36, -0.10), "bin": (-0.21, -0.10)}, "outside its range"),
        ({"object": (-0.30, -0.10), "bin": (-0.19, -0.10)}, "the bin at (-0.19, -0.1) is outside its range"),
        ({"object": (-0.25, -0.10), "bin": (-0.21, -0.10)}, "too close"),
        ({"object": (-0.30,), "bin": (-0.21, -0.10)}, "must be an (x, y) pair"),
        ({"object": (-0.30, "left"), "bin": (-0.21, -0.10)}, "must be an (x, y) pair"),
        ({"object": (-0.30, float("nan")), "bin": (-0.21, -0.10)}, "finite"),
        ({"object_seen": (-0.30, -0.10, 0.0)}, "options['object_seen'] must be an (x, y) pair"),
    ],
)
def test_an_invalid_reset_layout_is_refused_naming_the_problem(options, words):
    env = PickPlaceEnv(ANY)
    with pytest.raises(ValueError) as err:
        env.reset(options=options)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_object_seen_changes_what_is_observed_not_the_physics():
    env = PickPlaceEnv(ANY)
    layout = {"object": (-0.2713, -0.0912), "bin": (-0.205, -0.1)}
    told, _ = env.reset(options=layout)
    noisy, info = env.reset(options={**layout, "object_seen": (-0.2683, -0.0912)})
    assert info["object"] == (-0.2713, -0.0912, 0.0)
    changed = [FEATURE_NAMES[i] for i in np.flatnonzero(told != noisy)]
    assert changed and all(name.startswith(("object", "bin_from_object")) for name in changed), changed


# --- 2. Markov over sampled continuous states --------------------------------------------
N_ACTIONS = PickPlaceEnv(ANY).lattice.n_actions
TOKENS = st.one_of(
    st.integers(0, N_ACTIONS - 1),
    st.sampled_from(["grasp", "grasp beside", "press", "carry", "carry high"]),
)
SEQUENCES = st.lists(TOKENS, min_size=1, max_size=8)
MARKOV = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def steer(env: PickPlaceEnv, token: Any) -> list[int]:
    """A token's actions from the gripper's state now: an action itself; "grasp"
    over the lattice xy nearest the object, down to the grasp level and engage
    ("beside": one step off it; "press": engage first, then down); "carry" up and
    over the bin's centre, release."""
    if isinstance(token, int):
        return [token]
    lat, scene, s = env.lattice, env.scene, env.state
    ix, iy, iz = lat.cell_indices(s.gripper)
    top = lat.index_of(scene.start[2], 2)
    if token.startswith(("grasp", "press")):
        ox, oy, _ = env.snapshot().object or (scene.start[0], scene.start[1], 0.0)
        tx, ty, tz = lat.index_of(ox, 0), lat.index_of(oy, 1), 1
        tx += 1 if token == "grasp beside" and tx + 1 < lat.shape[0] else 0
    else:
        bx, by, _ = env.snapshot().bin
        tx, ty, tz = lat.index_of(bx, 0), lat.index_of(by, 1), top if token == "carry high" else top - 1
    out = [lat.relative_action(2, 1)] * (top - iz)
    out += [lat.relative_action(0, 1 if tx > ix else -1)] * abs(tx - ix)
    out += [lat.relative_action(1, 1 if ty > iy else -1)] * abs(ty - iy)
    if token == "press":
        out.append(lat.engage)
    out += [lat.relative_action(2, -1)] * (top - tz)
    if token == "press":
        return out
    return out + [lat.engage if token.startswith("grasp") else lat.disengage]


def play(env: PickPlaceEnv, seed: int, tokens: list[Any]) -> list[tuple]:
    """Play the tokens from a reset with ``seed``, resetting (a new draw) at every
    episode's end; per step: (layout, state before, action, result, transition)."""
    lay = env.reset(seed=seed)[1]["layout"]
    out = []
    for token in tokens:
        for a in steer(env, token):
            before = env.state
            result = env.step(a)
            out.append(((lay["object"], lay["bin"]), before, a, result, env.last))
            if result[2] or result[3]:
                lay = env.reset()[1]["layout"]
                break
    return out


CACHED = PickPlaceEnv(ANY)
OTHER = SceneModel(ANY, cache=False, layouts=one_layout((-0.30, -0.10), (-0.21, -0.10)))  # physics of its own


@MARKOV
@given(st.integers(0, 2**16), SEQUENCES)
def test_markov_over_drawn_continuous_layouts(seed, tokens):
    """Each step recomputed from (layout, state) alone in a model with the cache
    off that shares nothing with the run's (its own physics world); the same (layout, state, action)
    met again (another path, another episode) gives the same outcome; the
    observation is the feature vector of the next state in that layout."""
    env = PickPlaceEnv(ANY, cache=False)
    seen: dict[tuple, Any] = {}
    steps = play(env, seed, tokens)
    for layout, state, a, (obs, reward, ended, truncated, info), t in steps:
        expected = transition_bits(t)
        fresh = OTHER.sibling(one_layout(*layout), cache=False)
        assert transition_bits(fresh.step(state, a)) == expected
        assert seen.setdefault((layout, state, a), expected) == expected
        features = FeatureView(fresh.lattice, fresh.bins, {0: layout[0]}).features(t.state)
        assert obs.tobytes() == features.tobytes()
        assert (reward, ended, info["rule_name"]) == (t.reward, t.rule.ends, t.rule.name)
    # with the cache on and shared across examples, the same trajectory bit for bit
    again = play(CACHED, seed, tokens)
    assert [bits((lay, tuple(s), a, r[1:4])) + (r[0].tobytes(),) for lay, s, a, r, _ in again] == [
        bits((lay, tuple(s), a, r[1:4])) + (r[0].tobytes(),) for lay, s, a, r, _ in steps]
    assert [transition_bits(t) for *_, t in again] == [transition_bits(t) for *_, t in steps]


def test_the_markov_sequences_reach_grasps_releases_and_failures():
    """The steering above is not idle: over a few seeds it grasps, drops into the
    bin, misses it and knocks the object over."""
    env = PickPlaceEnv(ANY)
    rules = set()
    for seed in range(6):
        for tokens in (["grasp", "carry high"], ["grasp", "carry"], ["grasp beside"], ["press"], ["grasp", 0, "carry high"]):
            rules |= {t.rule.name for *_, t in play(env, seed, tokens)}
    assert {"first_grasp", "in_bin", "toppled", "default"} <= rules


def test_the_check_samples_transitions_are_a_drawn_episodes():
    """The check sample's model (every layout a bin slot of its own) and a drawn
    one-layout model of the same layout agree step by step on reward, rule, next
    state (but for the bin slot) and the feature vector."""
    sample = PickPlaceEnv(ANY)
    drawn = PickPlaceEnv(ANY, cache=False)
    for k in (0, 7, 31):
        lay = sample.layouts[k]
        sample.reset(options={"layout": k})
        drawn.reset(options={"object": lay["object"], "bin": lay["bin"]})
        for token in ["grasp", "carry high"]:
            for a in steer(drawn, token):
                code = sample.encode(sample.state)
                t1, r1 = sample.transition(code, a), sample.step(a)
                r2 = drawn.step(a)
                t2 = drawn.last
                assert (t1.reward, t1.rule, t1.path, t1.object, t1.bin) == (t2.reward, t2.rule, t2.path, t2.object, t2.bin)
                assert t1.state._replace(bin=0) == t2.state and t1.state.bin == k
                assert r1[0].tobytes() == r2[0].tobytes() and r1[1:4] == r2[1:4]
        assert r2[4]["rule_name"] == "in_bin"


# --- 3. the solver against a plain breadth-first search -----------------------------------
def breadth_first(env, start: int, limit: int, bound_checks: list[int] | None = None) -> tuple[int, float]:
    """The fewest actions to success from ``start`` and the best return among
    successes that short: layer by layer over ``plan_transition`` (``None``: the
    action ends in a contact, which ends the episode in failure). With
    ``bound_checks``, every edge met also checks that the solver's lower bound is
    consistent (no action lowers it by more than its cost of one; at most 1 before
    a success), which with its 0 at success makes it admissible."""
    layer, met = {start: 0.0}, {start}
    for depth in range(1, limit + 1):
        nxt: dict[int, float] = {}
        best = None
        for obs, ret in layer.items():
            for a in range(int(env.action_space.n)):
                t = env.plan_transition(obs, a)
                if t is None:
                    continue
                if bound_checks is not None and (t.success or not t.terminated):
                    after = 0 if t.success else env.lower_bound(env.encode(t.state))
                    assert env.lower_bound(obs) <= 1 + after, (env.decode(obs), a)
                    bound_checks.append(1)
                if t.success:
                    best = ret + t.reward if best is None else max(best, ret + t.reward)
                elif not t.terminated:
                    o = env.encode(t.state)
                    if o not in met or o in nxt:  # a state met in an earlier layer is no shorter here
                        met.add(o)
                        nxt[o] = max(nxt.get(o, -math.inf), ret + t.reward)
        if best is not None:
            return depth, best
        layer = nxt
    raise AssertionError(f"no success within {limit} actions")


@pytest.mark.parametrize("name, n, seed", [("anywhere", 3, 21), ("lattice moves", 1, 22)])
def test_the_solvers_optimum_on_sampled_layouts_is_the_breadth_first_searchs(name, n, seed):
    """Every sampled layout's least actions equal the search's; the best return too
    (the report's table: one +10 success, at most one +5 first grasp, every other
    action at most -1, so a success in n actions returns at most 17 - n, which the
    search's shortest reaches: nothing longer can do better). The solver's plan,
    played in a drawn episode of that layout, succeeds in that many actions; its
    bound is consistent on every edge the search meets."""
    scene = SCENES[name]
    env = sampled_env(scene, n, seed)
    optima = solve_layouts(env)
    assert [o.index for o in optima] == list(range(n))
    for k, opt in enumerate(optima):
        lay = env.layouts[k]
        assert (opt.object, opt.bin) == (lay["object"], lay["bin"])
        checks: list[int] = []
        depth, best = breadth_first(env, env.layout_start_obs(k), scene.max_actions, checks)
        assert len(checks) > 1000
        assert best == 17 - depth, (k, depth, best)
        assert (opt.least_actions, opt.best_return) == (depth, best), k
        play_env = PickPlaceEnv(scene)
        play_env.reset(options={"object": lay["object"], "bin": lay["bin"]})
        total, ended = 0.0, False
        for a in opt.optimum.actions:
            assert not ended
            _, reward, ended, _, info = play_env.step(a)
            total += reward
        assert info["is_success"] and total == opt.optimum.shortest_return == best


# --- 4. the refusals ------------------------------------------------------------------------
def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


ANYWHERE = (ROOT / "scenes" / "anywhere.toml").read_text()
NEEDS_FEATURES = 'scene.layout.object = "uniform"'


@pytest.mark.parametrize("agent", ["qlearning", "dyna-q"])
def test_a_table_learner_refuses_a_uniform_scene_in_one_line(tmp_path, agent):
    rc, out, err = cli("train", "--agent", agent, "--config", str(ROOT / "scenes" / "anywhere.toml"),
                       "--out-dir", str(tmp_path))
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"--agent {agent}" in err and 'observation = "features"' in err and "linear-q, dqn" in err
    assert not any(tmp_path.iterdir())  # refused before anything is written


@pytest.mark.parametrize(
    "edit, words",
    [
        (("capture = 0.0145", "capture = 0.014"), ("scene.gripper.capture = 0.014", "half a lattice diagonal")),
        (("capture = 0.0145", "capture = 0.015"), ("scene.gripper.capture = 0.015", "radii together")),
        (('bin = "uniform"', 'bin = "random"'), ("scene.layout", 'mixes "random" and "uniform"')),
        (("checks = 60", "checks = 60\nheld_out = 0.2"), ("scene.layout.held_out = 0.2",)),
        (('observation = "features"', 'observation = "egocentric"'), (NEEDS_FEATURES, 'observation = "features"')),
        (('observation = "features"\nbin_sight = 3', 'observation = "absolute"'), (NEEDS_FEATURES, 'observation = "features"')),
    ],
    ids=["capture below step/sqrt2", "capture at finger+object", "mixed", "held_out", "egocentric", "absolute"],
)
def test_a_bad_uniform_scene_is_refused_in_one_line_naming_the_key(tmp_path, edit, words):
    assert edit[0] in ANYWHERE
    path = _write(tmp_path, "bad", ANYWHERE.replace(*edit))
    rc, out, err = cli("train", "--config", str(path), "--out-dir", str(tmp_path / "runs"))
    assert rc == 2 and out == "", err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{path}:" in err or "bad.toml:" in err
    for w in words:
        assert w in err, err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_a_uniform_bin_alone_also_needs_features(tmp_path):
    text = ANYWHERE.replace('object = "uniform"', 'object = "fixed"').replace('observation = "features"\nbin_sight = 3',
                                                                             'observation = "egocentric"\nbin_sight = 3')
    rc, _, err = cli("train", "--config", str(_write(tmp_path, "bin", text)), "--out-dir", str(tmp_path / "runs"))
    assert rc == 2 and err.count("\n") == 1 and 'scene.layout.bin = "uniform"' in err


# --- 5. the solver's bound where the capture reaches a neighbouring lattice xy ------------
FINE = scene_from_mapping({**TABLE, "step": 0.01, "bin_sight": 6, "gripper": {"capture": 0.012},
                           "layout": {**TABLE["layout"], "checks": 1}})


def test_the_bound_stays_consistent_when_the_capture_reaches_a_neighbour():
    """Found here (fixed in ``SceneModel.grasp_xy``): with ``capture >= step`` (1.2 cm
    on a 1 cm lattice) an object released on the lattice can be grasped again from a
    neighbouring xy, as ``can_grasp`` and the physics agree, but the relative moves'
    lower bound counted the way to the object's own xy: from beside it, on the bin's
    side, the bound said 17 actions where 15 do. A* needs the bound consistent: no
    action lowers it by more than its cost of one."""
    from uarm_tui.sim.interface import Place
    from uarm_tui.sim.state import ArmState

    model = SceneModel(FINE, cache=False, layouts=one_layout((-0.24, -0.09), (-0.310493, -0.114504)))
    lat = model.lattice
    own, beside = (-0.24, -0.11), (-0.25, -0.11)  # the bin is to the left (-x)
    assert math.dist(own, beside) <= FINE.gripper.capture
    for engaged in (False, True):
        s = ArmState(lat.cell_of_point((*beside, 0.01)), engaged, Place.STANDING, lat.xy_of_point(*own), True, 0)
        if not engaged:
            assert model.can_grasp(s)
        for a in range(lat.n_actions):
            t = model.step(s, a)
            if t.success:
                assert model.lower_bound(s) <= 1
            elif not t.terminated:
                assert model.lower_bound(s) <= 1 + model.lower_bound(t.state), (engaged, lat.label(a))


@pytest.mark.parametrize("part, at", [("object", (-0.25, -0.10)), ("bin", (-0.25, -0.10))])
def test_reset_with_one_part_given_draws_the_other_to_fit_it(part, at):
    """Found here (fixed in ``uniform_episode.py``): with both parts uniform, a reset
    given only the object drew a whole layout and swapped the object in, so for
    37 of 50 seeds the drawn bin was too close to it and the reset was refused
    with an error about a bin the caller never gave."""
    env = PickPlaceEnv(ANY)
    other = "bin" if part == "object" else "object"
    drawn = set()
    for seed in range(50):
        _, info = env.reset(seed=seed, options={part: at})
        lay = info["layout"]
        assert lay[part] == at and can_succeed_by_geometry(ANY, lay["object"], lay["bin"])
        assert lay == env.reset(seed=seed, options={part: at})[1]["layout"]
        drawn.add(lay[other])
    assert len(drawn) == 50
    with pytest.raises(ValueError, match="outside its range"):
        env.reset(options={part: (-0.50, -0.10)})


def test_the_features_carry_the_continuous_positions_and_offsets():
    """By hand: a position scaled from the space to [-1, 1], an offset of ``d``
    lattice steps as ``d / (1 + |d|)`` (features.py's documented scaling), for
    drawn layouts before the first grasp; ``positions`` reads them back within
    float32's resolution (``offsets = "centre"``: to the object's and the bin's centres)."""
    env = PickPlaceEnv(dataclasses.replace(ANY, offsets="centre"))
    (x0, x1), (y0, y1) = ANY.x_range, ANY.y_range
    at = {name: i for i, name in enumerate(FEATURE_NAMES)}
    for seed in range(10):
        obs, info = env.reset(seed=seed)
        (ox, oy), (bx, by) = info["layout"]["object"], info["layout"]["bin"]
        gx, gy, gz = info["gripper"]
        want = {
            "object_x": 2 * (ox - x0) / (x1 - x0) - 1, "object_y": 2 * (oy - y0) / (y1 - y0) - 1,
            "bin_x": 2 * (bx - x0) / (x1 - x0) - 1, "bin_y": 2 * (by - y0) / (y1 - y0) - 1,
        }
        for name, d in (("object_dx", (ox - gx) / ANY.step), ("object_dy", (oy - gy) / ANY.step),
                        ("object_dz", -gz / ANY.step), ("bin_from_object_dx", (bx - ox) / ANY.step),
                        ("bin_from_object_dy", (by - oy) / ANY.step)):
            want[name] = d / (1 + abs(d))
        for name, value in want.items():
            assert obs[at[name]] == pytest.approx(value, abs=1e-6), name
        (px, py), (qx, qy) = env.features.positions(obs)
        assert (px, py, qx, qy) == pytest.approx((ox, oy, bx, by), abs=1e-7)


def _nearest(values: list[float], v: float) -> float:
    return min(values, key=lambda u: abs(u - v))


def _drop_target(scene: SceneConfig, bin_xy: tuple[float, float]) -> tuple[float, float]:
    """The interior lattice xy over the bin's opening (the object's footprint inside
    the walls, by hand) nearest the bin's centre."""
    (x0, x1), (y0, y1), _ = scene.ranges()
    b, r = scene.bin, scene.object.radius
    xs, ys = lattice_xs(x0, x1, scene.step)[1:-1], lattice_xs(y0, y1, scene.step)[1:-1]
    over = [(x, y) for x in xs for y in ys
            if abs(x - bin_xy[0]) + r <= b.half_width - b.wall + EPS and abs(y - bin_xy[1]) + r <= b.half_depth - b.wall + EPS]
    return min(over, key=lambda p: ((p[0] - bin_xy[0]) ** 2 + (p[1] - bin_xy[1]) ** 2, p))


def test_target_offsets_count_whole_steps_to_the_grasp_and_the_drop_point():
    """``offsets = "target"`` (scenes/anywhere.toml): the object's offsets are whole
    steps from the gripper to the lattice xy nearest the object, the bin's to its
    drop point nearest its centre, both worked out here from the coordinates;
    the continuous positions stay in ``object_x`` ... ``bin_y``. Checked at every
    step of the solver's plan on sampled layouts: the approach, and the carry
    (the object's offsets then 0, the bin's from the gripper)."""
    assert ANY.offsets == "target"
    sample = sampled_env(ANY, 6, 5)
    (x0, x1), (y0, y1), _ = ANY.ranges()
    xs, ys = lattice_xs(x0, x1, ANY.step), lattice_xs(y0, y1, ANY.step)
    at = {name: i for i, name in enumerate(FEATURE_NAMES)}
    places = set()
    for opt in solve_layouts(sample):
        env = PickPlaceEnv(ANY)
        obs, info = env.reset(options={"object": opt.object, "bin": opt.bin})
        (ox, oy), (bx, by) = opt.object, opt.bin
        grasp = (_nearest(xs, ox), _nearest(ys, oy))
        assert math.hypot(grasp[0] - ox, grasp[1] - oy) <= ANY.gripper.capture  # it can grasp there
        drop = _drop_target(ANY, (bx, by))
        for action in opt.optimum.actions:
            gx, gy, _ = info["gripper"]
            place = str(info["state"]["object"])
            places.add(place)
            target = grasp if place == "standing" else (gx, gy)
            d = {"object_dx": (target[0] - gx) / ANY.step, "object_dy": (target[1] - gy) / ANY.step,
                 "bin_dx": (drop[0] - gx) / ANY.step, "bin_dy": (drop[1] - gy) / ANY.step,
                 "bin_from_object_dx": (drop[0] - target[0]) / ANY.step,
                 "bin_from_object_dy": (drop[1] - target[1]) / ANY.step}
            for name, steps in d.items():
                assert steps == pytest.approx(round(steps), abs=1e-6), name  # whole steps
                assert obs[at[name]] == pytest.approx(steps / (1 + abs(steps)), abs=1e-6), name
            want = {"bin_x": 2 * (bx - x0) / (x1 - x0) - 1, "bin_y": 2 * (by - y0) / (y1 - y0) - 1}
            if place == "standing":
                want |= {"object_x": 2 * (ox - x0) / (x1 - x0) - 1, "object_y": 2 * (oy - y0) / (y1 - y0) - 1}
            for name, value in want.items():
                assert obs[at[name]] == pytest.approx(value, abs=1e-6), name
            obs, _, _, _, info = env.step(action)
        assert info["is_success"]
    assert places == {"standing", "held"}


def test_target_offsets_keep_a_lattice_objects_offsets_and_need_features(tmp_path):
    """On a lattice scene the object's nearest lattice xy is its own, so
    ``"target"`` changes only the bin's offsets (the bin sits between lattice
    points); without the feature view the setting is refused in one line."""
    lattice = scene_from_mapping(tomllib.loads((ROOT / "scenes" / "wide-features.toml").read_text())["scene"])
    centre, target = PickPlaceEnv(lattice), PickPlaceEnv(dataclasses.replace(lattice, offsets="target"))
    at = {name: i for i, name in enumerate(FEATURE_NAMES)}
    rng = np.random.default_rng(3)
    moved = 0
    for seed in range(20):
        a, _ = centre.reset(seed=seed)
        b, _ = target.reset(seed=seed)
        for _ in range(30):
            for name in ("object_dx", "object_dy", "object_dz", "object_x", "object_y", "bin_x", "bin_y"):
                assert a[at[name]] == b[at[name]], name
            moved += a[at["bin_dx"]] != b[at["bin_dx"]] or a[at["bin_dy"]] != b[at["bin_dy"]]
            action = int(rng.integers(centre.action_space.n))
            a, _, done, trunc, _ = centre.step(action)
            b, *_ = target.step(action)
            if done or trunc:
                break
    assert moved > 0
    text = (ROOT / "scenes" / "wide.toml").read_text().replace("[scene]\n", '[scene]\noffsets = "target"\n', 1)
    assert 'offsets = "target"' in text
    rc, out, err = cli("train", "--config", str(_write(tmp_path, "off", text)), "--out-dir", str(tmp_path / "runs"))
    assert rc == 2 and out == "" and err.count("\n") == 1 and 'scene.offsets = "target"' in err and "features" in err, err


# --- exploring starts at every height above the object ------------------------------------
def test_a_continuous_scenes_starts_cover_every_height_above_the_object():
    """Every lattice xy the gripper reaches, at every level above the object's top
    (worked out here from the scene's numbers), where the lattice scenes keep the
    start height alone."""
    env = PickPlaceEnv(ANY)
    nx, ny, nz = env.lattice.shape
    above = [iz for iz in range(nz) if iz * ANY.step > ANY.object.height + EPS]
    assert above == list(range(3, 8))  # 0.06 ... 0.14 m over a 0.04 m object
    assert sorted(env.start_positions) == sorted((ix, iy, iz) for ix in range(nx) for iy in range(ny) for iz in above)
    lattice = PickPlaceEnv(scene_from_mapping(tomllib.loads((ROOT / "scenes" / "wide-features.toml").read_text())["scene"]))
    assert {p[2] for p in lattice.start_positions} == {nz - 1}


def test_a_start_beside_the_bin_below_its_rim_is_lifted_and_no_start_touches_anything():
    """From each of 400 (drawn layout, start) pairs: the gripper starts where it was
    asked, or at the start height when that xy is within the fingers' radius of the
    bin's outline below its rim (plane geometry here); and the first move up knocks
    nothing (a start touching a body would push it)."""
    env = PickPlaceEnv(ANY)
    up = [env.action_label(a) for a in range(env.action_space.n)].index("move up")
    rng = np.random.default_rng(11)
    b, g = ANY.bin, ANY.gripper
    lifted = kept_low = 0
    for seed in range(400):
        where = env.start_positions[int(rng.integers(len(env.start_positions)))]
        _, info = env.reset(seed=seed, options={"gripper": where})
        x, y, z = env.lattice.point(*where)
        bx, by = info["layout"]["bin"]
        outside = math.hypot(max(abs(x - bx) - b.half_width, 0.0), max(abs(y - by) - b.half_depth, 0.0))
        touches = z < b.height - EPS and outside <= g.radius + EPS
        want = (x, y, ANY.start[2]) if touches else (x, y, z)
        assert info["gripper"] == pytest.approx(want, abs=1e-9), (seed, where)
        lifted += touches
        kept_low += not touches and z < b.height - EPS
        _, reward, done, _, step = env.step(up)
        assert step["rule_name"] in ("default",) and not done, (seed, where, step["rule_name"])
    assert lifted > 10 and kept_low > 50
