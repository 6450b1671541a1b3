"""One action's outcome, as the model computes it and the environment hands it out.

Each :class:`Transition` carries its encoded next state and the decoded next
state's description, shared by every transition into that state (the model keeps
one per state), so that a cached ``PickPlaceEnv.step`` is a dictionary lookup
plus a small dict; ``info`` is assembled from those fields when asked for. A
transition is kept in about a third of the bytes it took with a built ``info``
(docs/simulator.md, "Exact and fast")."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

from uarm_tui.sim.interface import BinPose, StateInfo, StepInfo
from uarm_tui.sim.lattice import Point
from uarm_tui.sim.rules import Rule
from uarm_tui.sim.state import ArmState, StateCodec


@dataclasses.dataclass(frozen=True, slots=True)
class Transition:
    """One action's outcome. Positions in metres; ``object`` is the object's base
    centre (where it landed, for terminal outcomes); ``bin`` is (x, y, angle).

    ``obs`` is ``state`` encoded; ``described`` is ``state`` as plain data
    (``StateCodec.describe``), shared with other transitions into it: read-only.
    ``described`` is a function of ``state``, so it is left out of comparisons and hashing.
    ``info`` is the environment's ``info`` for this step (see :func:`step_info`)
    but for ``layout``, which the environment adds (the same transition serves
    every layout with this bin)."""

    state: ArmState
    reward: float
    rule: Rule
    path: tuple[Point, ...]
    object: Point | None
    bin: BinPose
    obs: int = -1
    described: StateInfo = dataclasses.field(default_factory=dict, compare=False, repr=False)  # type: ignore[assignment]

    @property
    def info(self) -> StepInfo:
        """A new ``info`` dict (its ``state`` is the shared ``described``: copy it before changing it)."""
        return info_of(self.described, self.rule, self.path, self.object, self.bin)

    @property
    def terminated(self) -> bool:
        return self.rule.ends

    @property
    def success(self) -> bool:
        return self.rule.success


def step_info(
    codec: StateCodec,
    state: ArmState,
    rule: Rule | None,
    path: tuple[Point, ...],
    obj: Point | None,
    bin_pose: BinPose,
) -> StepInfo:
    """The ``info`` of a step that ended in ``state`` (``rule=None`` after a reset),
    all of :class:`StepInfo` but ``layout``, which the environment adds.
    Every value is immutable (tuples), so copies of it can share them."""
    return info_of(codec.describe(state), rule, path, obj, bin_pose)


def info_of(described: StateInfo, rule: Rule | None, path: tuple[Point, ...], obj: Point | None, bin_pose: BinPose) -> StepInfo:
    """:func:`step_info` from the state's description (whose ``gripper`` is the lattice point)."""
    return {  # type: ignore[typeddict-item]
        "state": described,
        "gripper": described["gripper"],
        "object": obj,
        "bin": bin_pose,
        "rule": 0 if rule is None else rule.number,
        "rule_name": "reset" if rule is None else rule.name,
        "path": path,
        "is_success": False if rule is None else rule.success,
    }


class Prediction(NamedTuple):
    """``SceneModel.predict`` for a move: its outcome if it makes no contact."""

    reward: float
    obs: int
    terminated: bool = False
    success: bool = False
