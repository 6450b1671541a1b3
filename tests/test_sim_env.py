"""The Gymnasium side: the checker, registration, spaces, rendering, encode/decode."""

from __future__ import annotations

import warnings

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import uarm_tui
from uarm_tui.sim import glyphs
from uarm_tui.sim import ArmState, PickPlaceEnv
from uarm_tui.sim.state import HELD, STANDING, TERMINAL_PLACES

NO_SPEC = "not having a spec"  # check_env's note for envs built without gymnasium.make


def checked(env) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    return [str(w.message) for w in caught]


@pytest.mark.parametrize("render_mode", [None, "ansi"])
def test_check_env_direct(render_mode):
    messages = checked(PickPlaceEnv(render_mode=render_mode))
    assert all(NO_SPEC in m for m in messages), messages


def test_check_env_registered():
    env = gymnasium.make(uarm_tui.ENV_ID)
    assert isinstance(env.unwrapped, PickPlaceEnv)
    assert checked(env.unwrapped) == []  # with a spec, alternative render modes are checked too


def test_registered_env_runs_under_gymnasiums_wrappers():
    env = gymnasium.make(uarm_tui.ENV_ID, render_mode="ansi")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the passive checker must find nothing to warn about
        obs, info = env.reset(seed=3)
        assert obs == env.unwrapped.start_obs and info["rule"] == 0
        for _ in range(5):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert env.observation_space.contains(obs)
            if terminated or truncated:
                env.reset()
        assert "top view" in env.render()


def test_spaces_and_actions():
    env = PickPlaceEnv()
    assert env.lattice.shape == (7, 4, 8)
    assert env.lattice.n_moves == 60
    assert env.action_space == gymnasium.spaces.Discrete(62)
    labels = [env.action_label(a) for a in range(62)]
    assert labels[60:] == ["engage", "disengage"]
    assert len(set(labels)) == 62
    targets = {env.lattice.target(a) for a in range(60)}
    xs, ys, zs = (sorted({p[i] for p in targets}) for i in range(3))
    assert xs == [-0.30, -0.28, -0.26, -0.24, -0.22]
    assert ys == [-0.10, -0.08]
    assert zs == [0.02, 0.04, 0.06, 0.08, 0.10, 0.12]
    assert env.observation_space == gymnasium.spaces.Discrete(env.codec.n)


def test_reset_is_the_start_pose():
    env = PickPlaceEnv()
    obs, info = env.reset(seed=123)
    assert obs == env.start_obs
    assert info["gripper"] == (-0.30, -0.10, 0.14)
    assert info["state"]["engaged"] is False
    assert info["object"] == (-0.30, -0.10, 0.0)
    assert info["bin"] == (-0.23, -0.09, 0.0)
    assert info["is_success"] is False and info["path"] == ()
    assert env.reset(seed=7)[0] == obs  # the scene is not randomised: every seed starts here


def test_move_path_is_thinned_and_ends_at_the_target():
    env = PickPlaceEnv(cache=False)
    env.reset()
    target = env.lattice.move_action(5, 2, 1)  # (-0.22, -0.08, 0.02): 0.14 away, 70 substeps
    *_, info = env.step(target)
    path = info["path"]
    assert 2 <= len(path) <= 30
    assert path[0] == (-0.30, -0.10, 0.14)
    assert path[-1] == env.lattice.target(target) == info["gripper"]
    zs = [p[2] for p in path]
    assert zs == sorted(zs, reverse=True)  # a straight line down


def test_render_ansi_draws_both_views():
    env = PickPlaceEnv(render_mode="ansi")
    env.reset()
    text = env.render()
    assert isinstance(text, str) and text.endswith("\n")
    lines = text.splitlines()
    assert "top view" in lines[0] and "side view" in lines[0]
    assert sum(1 for l in lines if l.startswith("y")) == 4  # one row per lattice y
    assert sum(1 for l in lines if "z0." in l) == 8  # one row per lattice height
    drawing = "\n".join(lines[1:-2])  # not the legend, which names every glyph
    assert "G" in drawing and glyphs.OBJECT in drawing and glyphs.WALL in drawing
    env.step(env.lattice.move_action(1, 1, 1))
    env.step(env.lattice.engage)
    assert "H" in env.render()


def test_render_without_mode_returns_none_and_bad_mode_is_refused():
    assert PickPlaceEnv().render() is None
    with pytest.raises(ValueError, match="render_mode"):
        PickPlaceEnv(render_mode="human")


def test_every_observation_round_trips():
    codec = PickPlaceEnv().codec
    n = codec.n
    for obs in range(n):
        s = codec.decode(obs)
        assert codec.encode(s) == obs
    assert n == 7 * 4 * 8 * 2 * (2 * 7 * 4 + codec.grasp_levels + len(TERMINAL_PLACES))


@pytest.mark.parametrize("obs", [-1, -100, "n", "n+1", "10n"])
def test_decode_refuses_out_of_range(obs):
    codec = PickPlaceEnv().codec
    value = {"n": codec.n, "n+1": codec.n + 1, "10n": 10 * codec.n}.get(obs, obs)
    with pytest.raises(ValueError, match="outside"):
        codec.decode(value)


CODEC = PickPlaceEnv().codec


@st.composite
def arm_states(draw) -> ArmState:
    lat = CODEC.lattice
    gripper = draw(st.integers(0, lat.n_cells - 1))
    engaged = draw(st.booleans())
    place = draw(st.sampled_from([STANDING, HELD, *TERMINAL_PLACES]))
    if place == STANDING:
        return ArmState(gripper, engaged, place, draw(st.integers(0, lat.n_xy - 1)), draw(st.booleans()))
    if place == HELD:
        return ArmState(gripper, engaged, place, draw(st.integers(1, CODEC.grasp_levels)), True)
    return ArmState(gripper, engaged, place, 0, False)


@settings(max_examples=300, deadline=None)
@given(arm_states())
def test_every_state_round_trips(state):
    obs = CODEC.encode(state)
    assert 0 <= obs < CODEC.n
    assert CODEC.decode(obs) == state
