"""The solver's bound for relative moves, where every move is one lattice step.

With lattice moves any point is one action away, so ``SceneModel.lower_bound``
counts whole moves. With relative moves a plan is as long as the distance it
covers, so the bound counts lattice steps (a Manhattan distance): to the object's
column (or one within the fingers' capture) and down to a grasp level, the engage (after a disengage, if closed), the
lift that brings the object's base up to the rim, the steps to the nearest drop
point and the release. Each part is a step no successful plan can skip, and no
action lowers the bound by more than its own cost, so A* with it stays exact.
"""

from __future__ import annotations

from typing import Protocol

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.lattice import Lattice
from uarm_tui.sim.state import ArmState


class SceneModel(Protocol):
    """What the bound reads of ``sim.model.SceneModel`` (which calls it)."""

    scene: SceneConfig
    lattice: Lattice

    def drop_xy(self, slot: int) -> tuple[tuple[int, int], ...]: ...

    def grasp_xy(self, s: ArmState) -> tuple[tuple[int, int], ...]: ...


def _to_drop(model: SceneModel, slot: int, ix: int, iy: int) -> int:
    drops = model.drop_xy(slot)
    if not drops:
        return model.scene.max_actions + 1
    return min(abs(ix - dx) + abs(iy - dy) for dx, dy in drops)


def relative_lower_bound(model: SceneModel, s: ArmState) -> int:
    """At least this many actions are needed to succeed from the non-terminal ``s``."""
    lat, scene = model.lattice, model.scene
    ix, iy, iz = lat.cell_indices(s.gripper)
    rim = scene.levels(scene.bin.height, "bin.height")
    if s.holding:
        over = _to_drop(model, s.bin, ix, iy)
        if over == 0:
            return 1
        return over + max(0, rim + s.slot - iz) + 1
    top_grasp = scene.levels(scene.object.height, "object.height") - 1
    # to a grasping xy (the object's own, or one within the fingers' capture), then on to a drop point
    via = min(abs(ix - ox) + abs(iy - oy) + _to_drop(model, s.bin, ox, oy) for ox, oy in model.grasp_xy(s))
    grip = 2 if s.engaged else 1
    return via + max(0, iz - top_grasp) + grip + rim + 1
