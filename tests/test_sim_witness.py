"""``sim.witness``: which start layouts can succeed, checked against the exact solver."""

from __future__ import annotations

import dataclasses

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.solver import solve_layouts
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.factory import scene_from_mapping, scene_model
from uarm_tui.sim.layouts import enumerate_layouts
from uarm_tui.sim.model import SceneModel
from uarm_tui.sim.witness import can_succeed, solvable_layouts, start_layouts

# relative moves, object and bin anywhere: 12 candidate layouts whose shortest
# successes take 14 to 20 actions, so a limit of 16 keeps some and drops others
BOTH = {"actions": "relative", "layout": {"object": "random", "bin": "random"}}
LIMIT = 16


def test_a_fixed_scene_starts_in_its_configured_layout():
    scene = SceneConfig()
    got = start_layouts(scene)
    assert len(got.layouts) == 1 and got == enumerate_layouts(scene)
    assert got.layouts[0].object == (scene.object.x, scene.object.y) and got.layouts[0].bin == (scene.bin.x, scene.bin.y)


def test_the_kept_layouts_are_exactly_those_the_solver_solves_within_the_limit():
    """The reference is the exact A* solver over every candidate (with room to
    spare), not the witness plans or the breadth-first search."""
    roomy = scene_from_mapping({**BOTH, "max_actions": 40})
    candidates = enumerate_layouts(roomy)
    optima = solve_layouts(PickPlaceEnv(roomy, model=SceneModel(roomy, layouts=candidates)))
    expected = [(o.object, o.bin) for o in optima if o.least_actions <= LIMIT]
    assert 0 < len(expected) < len(candidates.layouts)  # the case is not trivial

    kept = start_layouts(scene_from_mapping({**BOTH, "max_actions": LIMIT}))
    assert [(lay.object, lay.bin) for lay in kept.layouts] == expected
    assert [lay.index for lay in kept.layouts] == list(range(len(expected)))  # re-indexed from 0
    assert kept.bins == candidates.bins  # every candidate's bin keeps its slot: the state codes do not change


def test_filtering_reads_the_model_and_changes_nothing_in_it():
    scene = scene_from_mapping({**BOTH, "max_actions": LIMIT})
    candidates = enumerate_layouts(scene)
    probe = SceneModel(scene, layouts=candidates)
    kept = solvable_layouts(probe)
    assert probe.layouts == candidates.layouts and probe.bins == candidates.bins
    assert len(kept) < len(candidates.layouts)
    for lay in candidates.layouts:  # can_succeed agrees with the filtering, layout by layout
        assert can_succeed(probe, probe.start_state_of(lay.index)) == any((k.object, k.bin) == (lay.object, lay.bin) for k in kept)


def test_the_environment_and_the_factory_use_the_kept_layouts():
    scene = scene_from_mapping({**BOTH, "max_actions": LIMIT})
    kept = tuple(lay.info() for lay in start_layouts(scene).layouts)
    assert PickPlaceEnv(scene).layouts == kept
    assert PickPlaceEnv(scene, model=scene_model(scene)).layouts == kept


def test_a_random_scene_model_must_be_handed_its_layouts():
    scene = scene_from_mapping({"layout": {"object": "random"}})
    with pytest.raises(ValueError, match="needs its layouts"):
        SceneModel(scene)


def test_a_random_scene_where_nothing_can_succeed_is_refused_in_one_line():
    scene = dataclasses.replace(scene_from_mapping(BOTH), max_actions=5)
    with pytest.raises(UarmError, match="none of its 12 layouts can succeed within scene.max_actions = 5") as err:
        start_layouts(scene)
    assert "\n" not in str(err.value)
