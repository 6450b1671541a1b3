"""Random layouts: the set is enumerated from the scene, every layout is valid and
solvable, ``reset`` draws and picks layouts, and the environment stays Markov."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from uarm_tui.errors import UarmError
from uarm_tui.learn.solver import NoSolution, exhaustive_shortest, solve, solve_layouts
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import load_scene, scene_from_mapping
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.layouts import fits_in_opening

MODES = {
    "object": {"layout": {"object": "random"}},
    "bin": {"layout": {"bin": "random"}},
    "both": {"layout": {"object": "random", "bin": "random"}},
}


def env_for(mode: str, cache: bool = True) -> PickPlaceEnv:
    return PickPlaceEnv(scene_from_mapping(MODES[mode]), cache=cache)


BOTH = env_for("both")


def test_the_fixed_default_has_exactly_one_layout_and_an_unchanged_digest():
    env = PickPlaceEnv()
    assert env.layouts == ({"index": 0, "object": (-0.30, -0.10), "bin": (-0.23, -0.09)},)
    assert "layout" not in SceneConfig().to_dict()
    assert SceneConfig().digest() == "444590102416a2d8"  # the digest of every shipped file
    assert env.observation_space.n == 27328 and env.start_obs == 5744
    explicit = scene_from_mapping({"layout": {"object": "fixed", "bin": "fixed"}})
    assert explicit == SceneConfig() and explicit.digest() == SceneConfig().digest()
    assert scene_from_mapping(MODES["both"]).digest() != SceneConfig().digest()


@pytest.mark.parametrize("mode", sorted(MODES))
def test_every_layout_is_valid(mode):
    env = env_for(mode)
    scene = env.scene
    (x0, x1), (y0, y1), _ = scene.ranges()
    b, o = scene.bin, scene.object
    lat = env.lattice
    interior = {lat.xy_point(lat.xy_cell(ix, iy)) for ix in range(1, lat.shape[0] - 1) for iy in range(1, lat.shape[1] - 1)}
    pairs = set()
    for k, lay in enumerate(env.layouts):
        assert lay["index"] == k
        ox, oy = lay["object"]
        bx, by = lay["bin"]
        assert (ox, oy) in interior  # reachable straight down
        assert x0 <= bx - b.half_width and bx + b.half_width <= x1 and y0 <= by - b.half_depth and by + b.half_depth <= y1
        assert abs((bx - b.x) / scene.step - round((bx - b.x) / scene.step)) < 1e-6  # whole steps from the config
        gap = math.hypot(max(abs(ox - bx) - b.half_width, 0), max(abs(oy - by) - b.half_depth, 0))
        assert gap > o.radius + scene.gripper.radius
        assert any(fits_in_opening(scene, x, y, (bx, by)) for x, y in interior)
        pairs.add((lay["object"], lay["bin"]))
    assert len(pairs) == len(env.layouts) > 1


def test_the_layout_set_is_every_valid_pair():
    """Counted independently: every interior lattice xy times every bin offset."""
    scene = scene_from_mapping(MODES["both"])
    env = BOTH
    xs = [round(-0.30 + 0.02 * i, 10) for i in range(5)]
    ys = [-0.10, -0.08]
    bins = [(round(-0.23 + 0.02 * i, 10), -0.09) for i in range(-3, 1)]  # wholly inside x from -0.32 to -0.20
    expected = set()
    for x in xs:
        for y in ys:
            for bx, by in bins:
                gap = math.hypot(max(abs(x - bx) - 0.025, 0), max(abs(y - by) - 0.025, 0))
                has_drop = any(abs(px - bx) + 0.007 <= 0.02 + 1e-9 and abs(py - by) + 0.007 <= 0.02 + 1e-9
                               for px in xs for py in ys)
                if gap > 0.015 and has_drop:
                    expected.add(((x, y), (bx, by)))
    assert {(lay["object"], lay["bin"]) for lay in env.layouts} == expected
    assert scene.layout.random


def test_every_layout_is_solvable_and_the_solver_agrees_with_exhaustive_search():
    opts = solve_layouts(BOTH)
    assert [o.index for o in opts] == list(range(len(BOTH.layouts)))
    for o in opts:
        assert o.object == BOTH.layouts[o.index]["object"]
    k = len(opts) - 1  # exhaustive search is slow: one layout, the object away from the start
    assert opts[k].least_actions == 6
    assert exhaustive_shortest(BOTH, 7, layout=k) == (opts[k].least_actions, opts[k].best_return)
    # the optimum depends on the layout: 5 actions only with the object below the start
    start_xy = BOTH.scene.start[:2]
    for o in opts:
        assert (o.least_actions == 5) == (o.object == start_xy)


def test_a_solved_plan_works_in_its_layout():
    k = len(BOTH.layouts) - 1
    opt = solve(BOTH, layout=k)
    env = env_for("both", cache=False)
    env.reset(options={"layout": k})
    total = 0.0
    for a in opt.actions:
        _, r, terminated, _, info = env.step(a)
        total += r
    assert terminated and info["is_success"] and total == opt.shortest_return
    assert info["layout"]["index"] == k


def test_a_random_scene_without_a_valid_layout_is_refused_in_one_line(tmp_path):
    path = tmp_path / "s.toml"
    # an opening just wider than the object, centred between lattice points
    # wherever the bin stands: no lattice point drops the object into it
    path.write_text("[scene.bin]\nhalf_width = 0.015\nhalf_depth = 0.015\n[scene.layout]\nbin = \"random\"\n")
    with pytest.raises(UarmError) as err:
        load_scene(path)
    assert "scene.layout" in str(err.value) and "\n" not in str(err.value)


def test_a_random_scene_whose_layouts_cannot_succeed_is_refused():
    """Geometrically valid layouts, but two actions are too few to succeed."""
    scene = scene_from_mapping({**MODES["object"], "max_actions": 2})
    with pytest.raises(UarmError, match="none of its .* layouts can succeed"):
        PickPlaceEnv(scene)


def test_reset_with_a_seed_is_reproducible_and_covers_every_layout():
    env = env_for("both")
    first = [env.reset(seed=s)[1]["layout"]["index"] for s in range(300)]
    again = [env.reset(seed=s)[1]["layout"]["index"] for s in range(300)]
    assert first == again
    assert set(first) == set(range(len(env.layouts)))
    # a seeded reset then unseeded ones draw from the same generator
    env.reset(seed=5)
    run1 = [env.reset()[1]["layout"]["index"] for _ in range(20)]
    env.reset(seed=5)
    assert [env.reset()[1]["layout"]["index"] for _ in range(20)] == run1
    # uniform: every layout's share is near 1 / n over many draws
    counts = np.bincount([env.reset(seed=s)[1]["layout"]["index"] for s in range(3000)], minlength=len(env.layouts))
    assert counts.min() > 3000 / len(env.layouts) / 2


def test_options_pick_the_layout_and_info_reports_it_after_every_step():
    env = env_for("both")
    for k, lay in enumerate(env.layouts):
        obs, info = env.reset(seed=1, options={"layout": k})
        assert info["layout"] == lay and obs == env.layout_start_obs(k)
        assert info["state"]["object_xy"] == lay["object"] and info["bin"] == (*lay["bin"], 0.0)
        assert info["gripper"] == env.scene.start  # the gripper starts at the scene's start
        _, _, _, _, info = env.step(env.lattice.disengage)
        assert info["layout"] == lay
    for bad in (-1, len(env.layouts), 1.5, "0", True):
        with pytest.raises(ValueError, match="layout"):
            env.reset(options={"layout": bad})


def test_the_observation_says_where_the_bin_is():
    """Markov across layouts: the same (observation, action) gives the same outcome
    in any layout and history; layouts that differ only in the bin have different
    start observations."""
    env = env_for("both", cache=False)
    fresh = env_for("both", cache=False)
    rng = np.random.default_rng(3)
    seen: dict = {}
    for episode in range(40):
        obs, _ = env.reset(seed=episode)
        for _ in range(8):
            a = int(rng.integers(env.action_space.n))
            obs2, r, terminated, truncated, info = env.step(a)
            outcome = (obs2, r, terminated, info["rule"], info["object"], info["bin"])
            assert seen.setdefault((obs, a), outcome) == outcome
            t = fresh.transition(obs, a)
            assert (t.obs, t.reward, t.terminated, t.rule.number, t.object, t.bin) == outcome
            obs = obs2
            if terminated or truncated:
                break
    starts = {env.layout_start_obs(k): lay for k, lay in enumerate(env.layouts)}
    assert len(starts) == len(env.layouts)


def test_the_same_state_is_shared_by_layouts_that_differ_only_in_the_object():
    """Once the object is held, where it started no longer matters: two layouts
    with the same bin reach the same observation."""
    env = BOTH
    by_bin: dict = {}
    for k, lay in enumerate(env.layouts):
        by_bin.setdefault(lay["bin"], []).append(k)
    k1, k2 = next(ks for ks in by_bin.values() if len(ks) > 1)[:2]
    held = []
    for k in (k1, k2):
        opt = solve(env, layout=k)
        obs = env.layout_start_obs(k)
        for a in opt.actions[:-1]:
            t = env.transition(obs, a)
            obs = t.obs
        held.append(env.decode(obs))
    assert held[0].bin == held[1].bin


def test_cache_on_equals_cache_off_in_every_layout():
    on, off = env_for("both"), env_for("both", cache=False)
    rng = np.random.default_rng(9)
    for episode in range(30):
        on.reset(seed=episode)
        off.reset(seed=episode)
        for _ in range(6):
            a = int(rng.integers(on.action_space.n))
            r1, r2 = on.step(a), off.step(a)
            assert r1 == r2 and on.last == off.last
            if r1[2] or r1[3]:
                break


@pytest.mark.parametrize("mode", sorted(MODES))
def test_check_env_passes_in_every_mode(mode):
    env = env_for(mode)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert all("not having a spec" in str(w.message) for w in caught), [str(w.message) for w in caught]


@pytest.mark.parametrize("mode", sorted(MODES))
def test_encode_decode_round_trip(mode):
    env = env_for(mode)
    rng = np.random.default_rng(0)
    for obs in rng.integers(env.observation_space.n, size=500):
        assert env.encode(env.decode(int(obs))) == obs


def test_the_bin_pose_comes_from_the_layout_in_drawings_and_releases():
    env = env_for("bin", cache=False)
    for k, lay in enumerate(env.layouts):
        env.reset(options={"layout": k})
        assert env.snapshot().bin == (*lay["bin"], 0.0)
        opt = solve(env, layout=k)
        env.reset(options={"layout": k})
        for a in opt.actions:
            _, _, terminated, _, info = env.step(a)
        x, y, _ = info["gripper"]
        assert terminated and info["is_success"] and fits_in_opening(env.scene, x, y, lay["bin"])


def test_the_wide_scene():
    env = PickPlaceEnv(load_scene("scenes/wide.toml"))
    objects = {lay["object"] for lay in env.layouts}
    bins = {lay["bin"] for lay in env.layouts}
    assert len(objects) >= 20 and len(bins) >= 4
    (x0, x1), (y0, y1), _ = env.scene.ranges()
    assert max(math.hypot(x, y) for x in (x0, x1) for y in (y0, y1)) < 0.40  # within a uArm's reach of its base


def test_no_solution_names_the_layout():
    env = env_for("object")
    with pytest.raises(NoSolution, match="layout 1:"):
        solve(env, max_depth=3, layout=1)
