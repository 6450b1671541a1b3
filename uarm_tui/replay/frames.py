"""Snapshots of a replay for drawings: the start, then the state after each step.

``replay --print`` and the dashboard's replay stepper draw the same frames with
:func:`uarm_tui.sim.factory.draw`.
"""

from __future__ import annotations

from collections.abc import Sequence

from uarm_tui.learn.episode import StepRecord
from uarm_tui.replay.format import Replay
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import Lattice, SceneSnapshot, start_layouts
from uarm_tui.sim.interface import LayoutInfo, Place


def start_snapshot(scene: SceneConfig, layout: LayoutInfo | None = None, start: Sequence[int] | None = None) -> SceneSnapshot:
    """Where everything is after ``reset``: gripper at the start (or at lattice point
    ``start``: an exploring start), open; object standing, bin in place, both where
    ``layout`` (random scenes) or the scene puts them (a uniform object at its
    continuous position, any other on its lattice xy)."""
    lat = Lattice(scene)
    o, b = scene.object, scene.bin
    gripper = lat.cell_point(lat.cell_of_point(scene.start) if start is None else lat.cell(*start))
    (ox, oy), (bx, by) = (layout["object"], layout["bin"]) if layout is not None else ((o.x, o.y), (b.x, b.y))
    if scene.layout.object != "uniform":  # a uniform object stands where its layout put it, off the lattice
        ox, oy = lat.xy_point(lat.xy_of_point(ox, oy))
    return SceneSnapshot(gripper, False, False, (ox, oy, 0.0), Place.STANDING, (float(bx), float(by), 0.0))


def replay_layout(replay: Replay) -> LayoutInfo | None:
    """The recorded start layout of a random scene's replay, as ``info["layout"]``
    has it; ``None`` for a fixed scene (or an index the scene does not have).
    The header's ``layout_at`` says where it puts the object and the bin; a
    replay written before that field existed has only the index, looked up in
    the scene's layouts (which builds the simulator)."""
    k = replay.header.get("layout")
    if k is None:
        return None
    at = replay.header.get("layout_at")
    if at is not None:
        return {"index": int(k), "object": tuple(at["object"]), "bin": tuple(at["bin"])}  # type: ignore[typeddict-item]
    layouts = start_layouts(replay.scene)
    return layouts[int(k)] if 0 <= int(k) < len(layouts) else None


def step_snapshot(step: StepRecord) -> SceneSnapshot:
    """Where everything is after ``step``."""
    return SceneSnapshot(step.gripper, step.engaged, step.holding, step.object, step.object_status, step.bin)


def snapshots(replay: Replay) -> list[SceneSnapshot]:
    """Frame 0 is the start; frame k is the state after step k."""
    return [start_snapshot(replay.scene, replay_layout(replay), replay.header.get("start"))] + [step_snapshot(s) for s in replay.steps]
