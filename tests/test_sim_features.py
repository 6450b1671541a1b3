"""The feature observation (``[scene] observation = "features"``, ``sim/features.py``).

Its docstring claims: a fixed-length float vector in [-1, 1], a function of the
full state (so as Markov as the absolute view, which is), laid out as
``FEATURE_NAMES`` says. Checked over every state reachable through the public
``transition`` (a breadth-first search of our own) in the default scene and a
scene of random layouts: distinct states never share a vector (so the vector
determines the state, and with it every outcome), every component is in
[-1, 1], ``obs_index`` gives each vector's state code back, and the start
state's vector is what the README's geometry gives by hand.
"""

from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from uarm_tui.sim.config import BinSpec, LayoutSpec, SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.features import FEATURE_NAMES, N_FEATURES

FEATURES = dataclasses.replace(SceneConfig(), observation="features")
# Random layouts in a space one column narrower, with a bin 1 cm narrower to fit it: 6 layouts
# (the object at 3 xy, the bin at 2 x), all four endings reachable, 10k states rather than the
# full-size scene's 28k (12 layouts), the same claims over layouts that move both bodies.
RANDOM = dataclasses.replace(
    FEATURES, actions="relative", layout=LayoutSpec(object="random", bin="random"),
    x_range=(-0.32, -0.22), bin=BinSpec(x=-0.245, half_width=0.02),
)


def reachable_codes(env: PickPlaceEnv, limit: int = 200_000) -> set[int]:
    """Every state code reachable from every layout's start, breadth first."""
    starts = [env.layout_start_obs(k) for k in range(len(env.layouts))]
    seen, queue = set(starts), deque(starts)
    while queue:
        code = queue.popleft()
        if env.decode(code).terminal:
            continue
        for a in range(env.action_space.n):
            t = env.transition(code, a)
            if t.obs not in seen:
                seen.add(t.obs)
                queue.append(t.obs)
        assert len(seen) < limit
    return seen


@pytest.mark.parametrize("scene", [FEATURES, RANDOM], ids=["default", "random-layouts"])
def test_every_reachable_state_has_its_own_vector_in_bounds(scene):
    env = PickPlaceEnv(scene)
    codes = reachable_codes(env)
    vectors = {}
    for code in codes:
        x = env.observe(code)
        assert x.shape == (N_FEATURES,) and x.dtype == np.float32
        assert np.all(x >= -1.0) and np.all(x <= 1.0), (env.decode(code), x)
        vectors.setdefault(x.tobytes(), []).append(code)
    clashes = [cs for cs in vectors.values() if len(cs) > 1]
    assert not clashes, [[env.decode(c) for c in cs] for cs in clashes[:3]]
    assert len(codes) > 100 and any(env.decode(c).terminal for c in codes)
    if env.scene.layout.random:  # layouts that move the object and the bin both
        assert len({lay["object"] for lay in env.layouts}) > 1 and len({lay["bin"] for lay in env.layouts}) > 1
    for code in codes:  # a record's index of a vector is its state code
        assert env.obs_index(env.observe(code).copy()) == code


def test_start_vector_is_the_readme_geometry_by_hand():
    # x from -0.32 to -0.20 (7 points), y from -0.12 to -0.06 (4), z 0 to 0.14 (8);
    # gripper at (-0.30, -0.10, 0.14): indices (1, 1, 7); object below it; bin at (-0.23, -0.09): (4.5, 1.5)
    env = PickPlaceEnv(FEATURES)
    obs, _ = env.reset(seed=0)
    by_name = dict(zip(FEATURE_NAMES, obs.tolist()))
    expect = {
        "gripper_x": 2 * 1 / 6 - 1, "gripper_y": 2 * 1 / 3 - 1, "gripper_z": 1.0, "engaged": 0.0,
        "standing": 1.0, "held": 0.0, "grasped_before": 0.0, "grasp_level": 0.0,
        "object_x": 2 * 1 / 6 - 1, "object_y": 2 * 1 / 3 - 1, "bin_x": 2 * 4.5 / 6 - 1, "bin_y": 0.0,
        "object_dx": 0.0, "object_dy": 0.0, "object_dz": -7 / 8,
        "bin_dx": 3.5 / 4.5, "bin_dy": 0.5 / 1.5, "bin_from_object_dx": 3.5 / 4.5, "bin_from_object_dy": 0.5 / 1.5,
    }
    for name, value in expect.items():
        assert by_name[name] == pytest.approx(value, abs=1e-6), name


def test_the_feature_env_passes_gymnasiums_checker_and_hands_out_copies():
    env = PickPlaceEnv(FEATURES)
    check_env(env, skip_render_check=True)
    a, _ = env.reset(seed=0)
    a[0] = 99.0  # the caller's own copy: the next reset is unchanged
    b, _ = env.reset(seed=0)
    assert b[0] != 99.0


def test_the_vector_follows_a_grasp_and_a_carry():
    env = PickPlaceEnv(FEATURES)
    env.reset(seed=0)
    names = FEATURE_NAMES
    x, *_ = env.step(0)  # straight down onto the object
    assert x[names.index("object_dz")] == pytest.approx(-1 / 2)
    x, r, *_ = env.step(env.lattice.engage)
    assert r == 5.0 and x[names.index("held")] == 1.0 and x[names.index("grasped_before")] == 1.0
    assert x[names.index("grasp_level")] == 1.0 and x[names.index("object_dx")] == 0.0


def _documented_features() -> list[tuple[str, str]]:
    """docs/simulator.md's table of components as (index range, full name) per name:
    ``_y`` after ``gripper_x`` is ``gripper_y`` (the last ``_part`` replaced)."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "simulator.md").read_text(encoding="utf-8")
    section = text.split("### The feature observation", 1)[1].split("\n\n", 3)[2]
    out, last = [], ""
    for first, second, names in re.findall(r"^\| (\d+)(?:-(\d+))? \| ([^|]+) \|", section, flags=re.M):
        for name in re.findall(r"`(\w+)`", names):
            last = last.rsplit("_", 1)[0] + name if name.startswith("_") else name
            out.append((f"{first}-{second}" if second else first, last))
    return out


def test_docs_list_the_features_as_feature_names_says():
    """A new observation field is FEATURE_NAMES, features.py, this table and this file
    (docs/architecture.md, "Adding an observation field"): the table cannot drift."""
    import re
    from pathlib import Path

    documented = _documented_features()
    assert [name for _, name in documented] == list(FEATURE_NAMES)
    for i, (span, name) in enumerate(documented):
        lo, _, hi = span.partition("-")
        assert int(lo) <= i <= int(hi or lo), (span, name, i)
    text = (Path(__file__).resolve().parent.parent / "docs" / "simulator.md").read_text(encoding="utf-8")
    assert re.findall(r"Box\(-1, 1, \((\d+),\)", text) == [str(N_FEATURES)]


def test_features_py_places_every_component_by_its_name():
    """No component at a literal index (``out[10]``, ``x[4:10]``): the order is FEATURE_NAMES' alone."""
    import ast

    import uarm_tui.sim.features as features

    tree = ast.parse(open(features.__file__, encoding="utf-8").read())
    literal = [
        node.lineno
        for node in ast.walk(tree)
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id in ("out", "x")
        and any(isinstance(n, ast.Constant) and isinstance(n.value, int) for n in ast.walk(node.slice))
    ]
    assert not literal, f"sim/features.py indexes the vector by number at lines {literal}"
