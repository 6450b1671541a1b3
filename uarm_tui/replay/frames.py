"""Snapshots of a replay for drawings: the start, then the state after each step.

``replay --print`` and the dashboard's replay stepper draw the same frames with
:func:`uarm_tui.sim.render.draw`.
"""

from __future__ import annotations

from uarm_tui.learn.episode import StepRecord
from uarm_tui.replay.format import Replay
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.lattice import Lattice
from uarm_tui.sim.render import SceneSnapshot
from uarm_tui.sim.state import STANDING


def start_snapshot(scene: SceneConfig) -> SceneSnapshot:
    """Where everything is after ``reset``: gripper at the start, open; object standing; bin home."""
    lat = Lattice(scene)
    o, b = scene.object, scene.bin
    gripper = lat.cell_point(lat.cell_of_point(scene.start))
    ox, oy = lat.xy_point(lat.xy_of_point(o.x, o.y))
    return SceneSnapshot(gripper, False, False, (ox, oy, 0.0), STANDING, (b.x, b.y, 0.0))


def step_snapshot(step: StepRecord) -> SceneSnapshot:
    """Where everything is after ``step``."""
    return SceneSnapshot(step.gripper, step.engaged, step.holding, step.object, step.object_status, step.bin)


def snapshots(replay: Replay) -> list[SceneSnapshot]:
    """Frame 0 is the start; frame k is the state after step k."""
    return [start_snapshot(replay.scene)] + [step_snapshot(s) for s in replay.steps]
