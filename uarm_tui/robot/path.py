"""Where the gripper's tip goes, step by step: the recorded moves, each raised by its lift.

One model of the path serves both the G-code (:mod:`uarm_tui.robot.gcode`) and
the clearance check (:mod:`uarm_tui.robot.clearance`), so the program sent is
the path checked. A move lifted by ``h`` is the recorded move translated ``h``
straight up: the tip first rises straight up where the move starts (by what
the previous move's lift has not already given), then follows the recorded
line ``h`` higher. After a lifted move the tip is ``h`` above the recorded
point, so the next move starts there and goes to its own target: a move that
is not lifted keeps its target, whatever happened before it. Engage and
disengage do not move the tip. Positions in scene metres, lifts in whole mm.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence, Union

GRIPS = ("engage", "disengage")  # the two labels that close / open the gripper; any other label is a move
Point = tuple[float, float, float]
# (step, record, previous record or None, where the tip is, how far it is raised in m) -> the move's lift, mm
LiftOf = Callable[[int, Any, Any, Point, float], float]


@dataclasses.dataclass(frozen=True)
class Leg:
    """One straight line of the tip."""

    start: Point
    end: Point
    rise: bool = False  # the straight rise that begins a lifted move


@dataclasses.dataclass(frozen=True)
class StepPath:
    """One episode step as the arm makes it."""

    step: int  # 1-based, as the listing numbers it
    rec: Any  # the step record (``label``, ``gripper``; the checks read ``holding``, ``object``, ``bin``)
    before: Any  # the previous step's record (None for the first step): what was held, where the bin stood
    legs: tuple[Leg, ...]  # empty for engage / disengage
    lift: float  # mm: how far this step's target is raised (0 for a grip, or a move not lifted)
    raised: float  # m: how far the tip is above its recorded position after the step


def legs_of(here: Point, raised: float, target: Sequence[float], lift_mm: float) -> tuple[Leg, ...]:
    """The legs of a move from ``here`` (``raised`` m above its recorded height) to ``target`` lifted ``lift_mm``."""
    lift = lift_mm / 1000.0
    end = (float(target[0]), float(target[1]), float(target[2]) + lift)
    legs: list[Leg] = []
    if lift > raised:  # rise the rest of the way first, straight up where the move starts
        top = (here[0], here[1], here[2] + lift - raised)
        legs.append(Leg(here, top, rise=True))
        here = top
    legs.append(Leg(here, end))
    return tuple(legs)


def step_paths(
    steps: Iterable[Any], start: Sequence[float], lifts: Union[Mapping[int, float], LiftOf, None] = None,
) -> Iterator[StepPath]:
    """Every step's legs, from the start pose; ``lifts`` maps a step to its lift in mm (absent: 0), or
    decides each move's lift as the path gets there."""
    table = lifts if isinstance(lifts, Mapping) else {}
    lift_of: LiftOf = lifts if callable(lifts) else (lambda k, rec, before, here, raised: table.get(k, 0.0))
    here: Point = (float(start[0]), float(start[1]), float(start[2]))
    raised, before = 0.0, None
    for k, rec in enumerate(steps, start=1):
        legs: tuple[Leg, ...] = ()
        lift = 0.0
        if rec.label not in GRIPS:
            lift = lift_of(k, rec, before, here, raised)
            legs = legs_of(here, raised, rec.gripper, lift)
            here, raised = legs[-1].end, lift / 1000.0
        yield StepPath(k, rec, before, legs, lift, raised)
        before = rec
