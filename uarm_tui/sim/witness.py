"""Which layouts can succeed: a random scene keeps only those.

Proving that a layout can be solved is cheap with a *witness*: one plain
successful episode, simulated (go above the object, straight down, engage, lift
until the object clears the rim, carry it over a drop point, release). Only a
layout for which no such witness works is searched exhaustively (breadth-first
over the simulator, up to ``scene.max_actions``), so the layout set is exact
without solving every layout optimally here; ``learn.solver`` does that once.

It sits above the model: it asks a finished :class:`SceneModel` of every
candidate layout, and :func:`start_layouts` hands the kept ones to the model
the environment uses.
"""

from __future__ import annotations

from typing import Iterator

from uarm_tui.errors import UarmError
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.layouts import Layout, LayoutSet
from uarm_tui.sim.uniform import candidate_layouts
from uarm_tui.sim.model import SceneModel
from uarm_tui.sim.state import ArmState


def start_layouts(scene: SceneConfig) -> LayoutSet:
    """The scene's start layouts: its one configured layout, or (random layouts)
    every candidate whose episode can succeed, re-indexed from 0 in order, with
    the bin positions of all candidates (so the state codes do not depend on which
    were kept). A random scene where none can succeed is an error."""
    candidates = candidate_layouts(scene)
    if not scene.layout.random:
        return candidates
    kept = solvable_layouts(SceneModel(scene, layouts=candidates))
    if not kept:
        raise UarmError(
            f"scene.layout (object = {scene.layout.object}, bin = {scene.layout.bin}): none of its "
            f"{len(candidates.layouts):,} layouts can succeed within scene.max_actions = {scene.max_actions}"
        )
    return LayoutSet(candidates.bins, kept)


def solvable_layouts(model: SceneModel) -> tuple[Layout, ...]:
    """The model's layouts whose episode can succeed, re-indexed from 0 in order."""
    kept: list[Layout] = []
    for lay in model.layouts:
        if can_succeed(model, model.start_state_of(lay.index)):
            kept.append(Layout(len(kept), lay.object, lay.bin, lay.bin_slot))
    return tuple(kept)


def can_succeed(model: SceneModel, start: ArmState) -> bool:
    """Whether some episode from ``start`` succeeds within ``scene.max_actions``.

    No witness plan at all means there is no grasp level at the object, or no
    move target from which the held object clears the rim: a release into the
    bin needs the held object carried across a wall above it, from a grasp, and
    every gripper position after a grasp is a move target. Then nothing can
    succeed, without searching."""
    limit = model.scene.max_actions
    plans = list(_witness_plans(model, start))
    if not plans:
        return False
    for plan in plans:
        if len(plan) <= limit and _succeeds(model, start, plan):
            return True
    return _search(model, start, limit)


def _succeeds(model: SceneModel, s: ArmState, plan: list[int]) -> bool:
    for a in plan:
        t = model.plan_step(s, a)
        if t is None or (t.terminated and not t.success):
            return False
        if t.success:
            return True
        s = t.state
    return False


def _witness_plans(model: SceneModel, start: ArmState) -> Iterator[list[int]]:
    """Plain pick-and-place plans: above the object at the top level, down to a
    grasp level, engage, up to a carrying level, over a drop point, release. With
    relative moves each leg becomes its lattice steps (z first when leaving the
    top plane, then x before y or y before x)."""
    if model.lattice.relative:
        for plan in _lattice_plans(model, start, waypoints=True):
            yield from _relative_plans(model, start, plan)
        return
    yield from _lattice_plans(model, start)


Waypoint = tuple[int, int, int]


def _relative_plans(model: SceneModel, start: ArmState, plan: list) -> Iterator[list[int]]:
    lat = model.lattice
    for xy_order in ((0, 1), (1, 0)):
        at = lat.cell_indices(start.gripper)
        out: list[int] = []
        for step in plan:
            if isinstance(step, int):  # engage or disengage
                out.append(step)
                continue
            top = at[2] == lat.shape[2] - 1
            for axis in ((2,) + xy_order) if top or step[2] > at[2] else (xy_order + (2,)):
                d = step[axis] - at[axis]
                out += [lat.relative_action(axis, 1 if d > 0 else -1)] * abs(d)
            at = step
        yield out


def _lattice_plans(model: SceneModel, start: ArmState, waypoints: bool = False) -> Iterator[list]:
    """The lattice-move plans (or, with ``waypoints``, their targets as lattice
    indices, engage and disengage as actions)."""
    lat, scene = model.lattice, model.scene
    _, _, tz = lat.target_shape
    ox, oy = lat.xy_indices(start.slot)
    sx, sy, _ = lat.cell_indices(start.gripper)
    grasp_levels = [iz for iz in range(1, tz + 1) if model.can_grasp(start._replace(gripper=lat.cell(ox, oy, iz)))]
    drops = model.drop_xy(start.bin)
    rim = lat.index_of(scene.bin.height, 2)
    move = (lambda ix, iy, iz: (ix, iy, iz)) if waypoints else lat.move_action
    for g in grasp_levels:
        carry = [iz for iz in range(1, tz + 1) if iz - g >= rim]  # the held object's base clears the rim
        for cz in carry[:1] + carry[-1:] if len(carry) > 1 else carry:
            approach = [] if (sx, sy) == (ox, oy) else [move(ox, oy, tz)]
            for dx, dy in drops:
                yield approach + [move(ox, oy, g), lat.engage, move(ox, oy, cz), move(dx, dy, cz), lat.disengage]


def _search(model: SceneModel, start: ArmState, limit: int) -> bool:
    """Breadth-first search for any success within ``limit`` actions."""
    layer, seen = [start], {start}
    for _ in range(limit):
        nxt = []
        for s in layer:
            for a in range(model.n_actions):
                t = model.plan_step(s, a)
                if t is None:
                    continue
                if t.success:
                    return True
                if not t.terminated and t.state not in seen:
                    seen.add(t.state)
                    nxt.append(t.state)
        if not nxt:
            return False
        layer = nxt
    return False
