"""``[scene] bin_sight``: before the grasp, the egocentric view sees the bin only
within N lattice steps. Checked both ways: a far bin is one code wherever it is,
rewards and terminations stay Markov, and the documented exception (which offset
a bin comes into sight at) occurs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.sim.config import least_bin_sight
from uarm_tui.sim.factory import load_scene
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.interface import Place

WIDE = load_scene(Path(__file__).resolve().parent.parent / "scenes" / "wide.toml")
BIN_DIGITS = slice(3, 5)


@pytest.fixture(scope="module")
def env() -> PickPlaceEnv:
    assert WIDE.bin_sight >= least_bin_sight(WIDE)
    return PickPlaceEnv(WIDE)


def far(env: PickPlaceEnv, s) -> bool:
    """Is the bin more than bin_sight steps from the gripper along x or y? From the
    positions in metres, not from the view's own arithmetic."""
    gx, gy, _ = env.lattice.cell_point(s.gripper)
    bx, by = env.model.bins[s.bin]
    return max(abs(bx - gx), abs(by - gy)) > env.scene.bin_sight * env.scene.step + 1e-9


def same_object_pairs(env: PickPlaceEnv):
    """Start states of layouts with the same object and different bins."""
    by_object: dict = {}
    for lay in env.model.layouts:
        by_object.setdefault(lay.object, []).append(env.model.start_state_of(lay.index))
    for starts in by_object.values():
        for i, a in enumerate(starts):
            for b in starts[i + 1:]:
                yield a, b


def test_a_far_bin_is_one_code_wherever_it_stands(env):
    view, checked = env.view, 0
    for a, b in same_object_pairs(env):
        looks_alike = view.observe(a) == view.observe(b)
        assert looks_alike == (far(env, a) and far(env, b)), (a, b)
        checked += 1
    assert checked > 50


def test_a_held_object_always_sees_the_bin_exactly(env):
    view = env.view
    for lay in env.model.layouts:
        s = env.model.start_state_of(lay.index)
        held = s._replace(place=Place.HELD, slot=1, engaged=True, grasped=True)
        other = [k for k in range(len(env.model.bins)) if k != s.bin]
        for k in other:
            assert view.observe(held) != view.observe(held._replace(bin=k))


def test_rewards_and_terminations_stay_markov_and_the_bin_comes_into_sight_unpredictably(env):
    """Walk the same seeded random actions in two layouts that differ only in the
    bin, while both look alike (both bins out of sight, object standing): every
    action gives both the same reward and termination. Where a step brings a bin
    into sight, the next observations may differ: the documented exception."""
    m, view = env.model, env.view
    rng = np.random.default_rng(0)
    compared = 0
    appeared_differently = 0
    for a, b in same_object_pairs(env):
        for _ in range(30):
            if view.observe(a) != view.observe(b):
                break
            outcomes = []
            for x in range(m.n_actions):
                ta, tb = m.step(a, x), m.step(b, x)
                assert (ta.reward, ta.terminated, ta.success) == (tb.reward, tb.terminated, tb.success), (a, b, x)
                compared += 1
                if not ta.terminated and not tb.terminated and ta.state.place == tb.state.place == Place.STANDING:
                    if view.observe(ta.state) != view.observe(tb.state):
                        appeared_differently += 1
                        seen = [view.split(view.observe(t.state))[BIN_DIGITS] for t in (ta, tb)]
                        assert not (far(env, ta.state) and far(env, tb.state)), seen
                    outcomes.append((ta.state, tb.state))
            if not outcomes:
                break
            a, b = outcomes[int(rng.integers(len(outcomes)))]
    assert compared > 200  # enough look-alike (state, action) pairs to mean something
    assert appeared_differently > 0


def test_bin_sight_is_left_out_of_scenes_that_do_not_use_it():
    plain = dataclasses.replace(WIDE, bin_sight=0)
    assert "bin_sight" not in plain.to_dict() and WIDE.to_dict()["bin_sight"] == 3
    assert plain.digest() != WIDE.digest()
