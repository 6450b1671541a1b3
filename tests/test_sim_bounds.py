"""Every [scene] setting is bounded by what the program can do, refused in one
line naming the key and its valid range; the solver reports its progress; and
``uarm-tui solve --layouts`` prints every layout's optimum."""

from __future__ import annotations

import dataclasses
import json
import typing

import pytest

from cli_helpers import run_cli
from uarm_tui.errors import UarmError
from uarm_tui.learn.solver import SolveProgress, solve, solve_layouts
from uarm_tui.settings import Choice, Range
from uarm_tui.sim.config import (
    MAX_LATTICE_POINTS,
    MAX_MOVES,
    MIN_SUBSTEP,
    SceneConfig,
    longest_substep,
)
from uarm_tui.sim.factory import scene_from_mapping
from uarm_tui.sim.env import PickPlaceEnv


def ranged_fields(cls, prefix=""):
    """Every (dotted key, field) of the scene, nested tables included."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            yield from ranged_fields(hints[f.name], f"{prefix}{f.name}.")
        else:
            yield prefix + f.name, f


def nest(key: str, value) -> dict:
    out: dict = {}
    node = out
    *tables, last = key.split(".")
    for t in tables:
        node = node.setdefault(t, {})
    node[last] = value
    return out


# bounded by the geometry checks instead of a range: positions inside the active
# space, the space itself within [-1, 1] m
BOUNDED_BY_GEOMETRY = {"x_range", "y_range", "z_range", "start", "object.x", "object.y", "bin.x", "bin.y"}


def test_every_scene_setting_has_a_bounded_range():
    for key, f in ranged_fields(SceneConfig):
        if key in BOUNDED_BY_GEOMETRY:
            continue
        valid = f.metadata.get("range") or f.metadata.get("choices")
        assert isinstance(valid, (Range, Choice)), key
        if isinstance(valid, Range):
            assert valid.lo is not None and valid.hi is not None, f"{key} is unbounded: {valid}"


@pytest.mark.parametrize("key", ["x_range", "y_range", "z_range"])
def test_the_active_space_is_bounded(key):
    with pytest.raises(UarmError, match=rf"scene\.{key} = \[-5, 0\.5\] must lie within \[-1, 1\] m"):
        scene_from_mapping({key: [-5.0, 0.5]})


def test_positions_are_bounded_by_the_space():
    with pytest.raises(UarmError, match="outside the active space"):
        scene_from_mapping({"object": {"x": 5.0}})
    with pytest.raises(UarmError, match="off the lattice"):
        scene_from_mapping({"start": [5.0, -0.1, 0.14]})


@pytest.mark.parametrize("key", [k for k, f in ranged_fields(SceneConfig) if isinstance(f.metadata.get("range"), Range)])
def test_a_value_past_either_bound_is_refused_naming_the_key_and_range(key):
    f = dict(ranged_fields(SceneConfig))[key]
    valid = f.metadata["range"]
    for value in (valid.lo - 1e-3 if not isinstance(f.default, int) else valid.lo - 1, valid.hi * 2 + 1):
        v = value if not isinstance(f.default, tuple) else [value] * len(f.default)
        with pytest.raises(UarmError) as err:
            scene_from_mapping(nest(key, v))
        text = str(err.value)
        assert text.startswith(f"scene.{key}") and str(valid) in text and "\n" not in text, text


def test_too_many_lattice_points_or_moves_are_refused_before_anything_runs():
    with pytest.raises(UarmError, match=f"at most {MAX_LATTICE_POINTS:,} are supported"):
        scene_from_mapping({"step": 0.002})  # 134k points: ran out of time and memory before
    with pytest.raises(UarmError, match=f"at most {MAX_MOVES:,} are supported"):
        scene_from_mapping({"step": 0.01, "z_range": [0.0, 0.2], "start": [-0.3, -0.1, 0.2]})  # 1,045 moves


def test_a_substep_that_could_miss_a_contact_is_refused():
    scene = SceneConfig()
    longest = longest_substep(scene)
    assert 0.002 < longest < 0.005  # the default substep is inside, the 5 mm one of the review is not
    with pytest.raises(UarmError, match=r"scene\.physics\.substep = 0\.003 could miss a contact"):
        scene_from_mapping({"physics": {"substep": 0.003}})
    with pytest.raises(UarmError, match=r"scene\.physics\.substep must be in \[0\.0005, 0\.01\], got 1e-09"):
        scene_from_mapping({"physics": {"substep": 1e-9}})
    assert MIN_SUBSTEP == 0.0005


def test_the_solver_reports_progress_for_every_layout():
    env = PickPlaceEnv(scene_from_mapping({"layout": {"bin": "random"}}))
    calls: list[SolveProgress] = []
    opts = solve_layouts(env, progress=calls.append)
    assert len(opts) == len(env.layouts) == 2
    assert {c.layout for c in calls} == {0, 1, 2} and all(c.layouts == 2 for c in calls)
    assert calls[-1].solved == 2  # the last call says all are done
    expanded = [c.expanded for c in calls if c.layout == 0]
    assert expanded == sorted(expanded) and max(expanded) == opts[0].optimum.expanded
    single: list[SolveProgress] = []
    solve(PickPlaceEnv(), progress=single.append)
    assert single[0].expanded == 0 and len(single) > 10


def test_solve_layouts_json(capsys, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[scene.layout]\nobject = "random"\nbin = "random"\n')
    rc, out, err = run_cli(capsys, "solve", "--config", str(path), "--layouts", "--json")
    assert rc == 0, err
    res = json.loads(out)
    env = PickPlaceEnv(scene_from_mapping({"layout": {"object": "random", "bin": "random"}}))
    assert [r["index"] for r in res["layouts"]] == list(range(len(env.layouts)))
    for row, lay in zip(res["layouts"], env.layouts):
        assert tuple(row["object"]) == lay["object"] and tuple(row["bin"]) == lay["bin"]
        assert set(row) == {"index", "object", "bin", "least_actions", "best_return"}
    assert sum(res["least_actions"].values()) == len(env.layouts)


def test_solve_layouts_table(capsys):
    rc, out, _ = run_cli(capsys, "solve", "--config", "scenes/wide.toml", "--layouts")
    assert rc == 0
    assert "least actions" in out and "optimal lengths:" in out
    assert "(-0.320, -0.120)" in out  # positions formatted for people


def test_solve_refuses_an_impossible_random_scene_in_one_line(capsys, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[scene]\nmax_actions = 2\n[scene.layout]\nobject = "random"\n')
    rc, _, err = run_cli(capsys, "solve", "--config", str(path))
    assert rc == 2 and "can succeed" in err and len(err.strip().splitlines()) == 1
