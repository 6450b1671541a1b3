"""Scene configuration: defaults, TOML loading, and one-line errors naming the file and key."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.sim import PickPlaceEnv, SceneConfig, load_scene
from uarm_tui.sim.config import BinSpec, ObjectSpec, PhysicsSpec


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return p


def load_error(tmp_path: Path, text: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(UarmError) as info:
        load_scene(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    assert info.value.exit_code == 2
    return message


def test_defaults_are_the_reports_scene():
    s = SceneConfig()
    assert (s.x_range, s.y_range, s.z_range, s.step) == ((-0.32, -0.20), (-0.12, -0.06), (0.0, 0.14), 0.02)
    assert s.counts() == (7, 4, 8)
    assert s.start == (-0.30, -0.10, 0.14)
    assert s.max_actions == 100


def test_no_file_and_an_empty_scene_table_give_the_defaults(tmp_path):
    assert load_scene(None) == SceneConfig()
    assert load_scene(write(tmp_path, "[scene]\n")) == SceneConfig()
    assert load_scene(write(tmp_path, "[learn]\nepsilon = 0.2\n")) == SceneConfig()


def test_values_are_read(tmp_path):
    s = load_scene(write(tmp_path, "[scene]\nmax_actions = 50\n[scene.bin]\nmass = 0.5\n[scene.physics]\nspeed = 0.2\n"))
    assert s.max_actions == 50 and s.bin.mass == 0.5 and s.physics.speed == 0.2
    assert s.digest() != SceneConfig().digest()
    assert SceneConfig(**{**{f.name: getattr(s, f.name) for f in dataclasses.fields(s)}}) == s


def test_round_trip_through_a_mapping():
    from uarm_tui.sim.factory import scene_from_mapping

    s = SceneConfig()
    assert scene_from_mapping(s.to_dict()) == s


@pytest.mark.parametrize(
    ("toml", "key"),
    [
        ("[scene.object]\nx = -0.40\n", "scene.object"),  # object outside the space
        ("[scene.object]\ny = -0.12\n", "scene.object"),  # on the boundary: the gripper cannot reach it
        ("[scene.object]\nx = -0.29\n", "scene.object"),  # between lattice points
        ("[scene.bin]\nx = -0.28\n", "scene.bin"),  # bin overlapping the object
        ("[scene.bin]\nx = -0.10\n", "scene.bin"),  # bin outside the space
        ("[scene.bin]\nwall = 0.03\n", "scene.bin.wall"),  # no opening
        ("[scene.bin]\nwall = 0.02\n", "scene.object.radius"),  # an opening too narrow for the object
        ("[scene]\nstep = 0.0\n", "scene.step"),  # non-positive step
        ("[scene]\nstep = -0.02\n", "scene.step"),
        ("[scene]\nstep = 0.03\n", "scene.z_range"),  # does not divide the space (0.14 / 0.03)
        ("[scene]\nstart = [-0.31, -0.10, 0.14]\n", "scene.start[0]"),  # start off the lattice
        ("[scene]\nstart = [-0.30, -0.10, 0.16]\n", "scene.start[2]"),  # above the space
        ("[scene]\nx_range = [-0.20, -0.32]\n", "scene.x_range"),
        ("[scene]\nz_range = [0.02, 0.14]\nstart = [-0.30, -0.10, 0.14]\n", "scene.z_range"),
        ("[scene]\ny_range = [-0.12, -0.10]\n", "scene.y_range"),  # too few points
        ("[scene.object]\nheight = 0.03\n", "scene.object.height"),  # not whole levels
        ("[scene.physics]\nsubstep = 0.01\n", "scene.physics.substep"),  # would tunnel through walls
        ("[scene.physics]\ndamping = 1.0\n", "scene.physics.damping"),
        ("[scene]\nmax_actions = 0\n", "scene.max_actions"),
        ("[scene]\nstepp = 0.02\n", "scene.stepp"),  # unknown key
        ("[scene.bin]\ncolour = 'red'\n", "scene.bin.colour"),
        ("[scene]\nstep = 'small'\n", "scene.step"),  # wrong type
        ("[scene]\nmax_actions = 10.5\n", "scene.max_actions"),
        ("[scene]\nmax_actions = true\n", "scene.max_actions"),
        ("[scene]\nstart = [-0.30, -0.10]\n", "scene.start"),
        ("[scene]\nbin = 3\n", "scene.bin"),
        ("[scene]\nstep = nan\n", "scene.step"),  # NaN
        ("[scene.object]\nradius = inf\n", "scene.object.radius"),
        ("[scene.object]\nmass = -1.0\n", "scene.object.mass"),
    ],
)
def test_bad_scene_names_the_file_and_the_key(tmp_path, toml, key):
    message = load_error(tmp_path, toml)
    assert key in message, message


def test_scene_must_be_a_table(tmp_path):
    assert "[scene]" in load_error(tmp_path, "scene = 3\n")


@pytest.mark.parametrize("text", ["[scene\n", "\xff\xfe", "[scene]\nstep = 0.02\nstep = 0.04\n"])
def test_broken_toml(tmp_path, text):
    p = tmp_path / "scene.toml"
    p.write_bytes(text.encode("latin-1"))
    with pytest.raises(UarmError, match=str(p)):
        load_scene(p)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(UarmError, match="no such file"):
        load_scene(tmp_path / "absent.toml")
    with pytest.raises(UarmError, match="directory"):
        load_scene(tmp_path)


def test_scenes_built_in_code_are_checked_too():
    with pytest.raises(ValueError, match="scene.object"):
        SceneConfig(object=ObjectSpec(x=-0.5))
    with pytest.raises(ValueError, match="scene.bin"):
        SceneConfig(bin=BinSpec(x=-0.29))
    with pytest.raises(ValueError, match="scene.physics.substep = 0.006 is longer than the thinnest body"):
        SceneConfig(physics=PhysicsSpec(substep=0.006))
    with pytest.raises(UarmError, match=r"scene.physics.substep must be in \[0.0005, 0.01\], got 0.02"):
        SceneConfig(physics=PhysicsSpec(substep=0.02))
    with pytest.raises(UarmError, match="scene.step"):
        SceneConfig(step=0.0)


def test_config_is_frozen():
    s = SceneConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.step = 0.01  # type: ignore[misc]


def test_another_valid_scene_runs(tmp_path):
    """A moved object and a taller bin: still a valid, solvable scene."""
    from uarm_tui.learn.solver import solve

    s = load_scene(write(tmp_path, "[scene.object]\nx = -0.28\n[scene.bin]\nheight = 0.10\n"))
    env = PickPlaceEnv(s)
    obs, info = env.reset()
    assert info["object"] == (-0.28, -0.10, 0.0)
    optimum = solve(env)
    assert optimum.least_actions >= 5
