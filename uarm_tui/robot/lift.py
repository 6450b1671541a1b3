"""Lifting a carried move that does not clear the bin's walls: the smallest whole mm that does.

The learned optimum carries the cylinder with its base exactly level with the
bin wall's top, which the simulator allows and a real arm would not survive
(:mod:`uarm_tui.robot.clearance`). Rather than refuse the episode, each carried
move that comes closer than ``[robot] clearance`` is raised straight up
(:mod:`uarm_tui.robot.path`) by the smallest whole number of mm that meets the
clearance along its whole path; a higher lift only raises the path further, so
that number is found by bisection. Moves in x and y are never changed, so the
object is released where the simulator released it; only the height of a
release that follows a lift changes, and that is accepted only when the object
is then wholly inside the bin's opening, so the longer drop still lands in the
bin. Moves made with nothing held (the approach, the grasp) keep their targets,
and a grasp that a lift would move higher is refused. A lift mends a carry
that only grazes the rim: one that drives the object into a wall, as the
simulator did when it struck the bin, is refused, since lifting it would make
the arm do something else than the learned episode.
The reach of the raised program is checked by the caller, line by line, with
:func:`uarm_tui.robot.reach.first_unreachable`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Sequence

from uarm_tui.robot.clearance import carried_gap, is_short, opening_spare
from uarm_tui.robot.path import Point, legs_of, step_paths

MAX_LIFT_MM = 500  # beyond any Swift Pro's reach (both arms together are 301 mm): no lift is ever larger


class CannotLift(ValueError):
    """No lift meets the clearance, or the one that does would change where the object lands."""


@dataclasses.dataclass(frozen=True)
class Lift:
    """One carried move raised: by how much, and how close the unraised move came."""

    step: int
    label: str
    mm: int
    gap: float  # m: the unraised move's least height over the wall's top (negative: below it)


@dataclasses.dataclass(frozen=True)
class RaisedRelease:
    """A disengage made higher than in the simulator, over the bin's opening."""

    step: int
    mm: float  # how much higher than the simulator's release
    spare: float  # m: how far the object's outline stays inside the opening's inner walls


@dataclasses.dataclass(frozen=True)
class LiftPlan:
    lifts: tuple[Lift, ...]
    releases: tuple[RaisedRelease, ...]

    def by_step(self) -> dict[int, float]:
        """The lifts as :func:`uarm_tui.robot.gcode.build_program` takes them (mm per step)."""
        return {lift.step: float(lift.mm) for lift in self.lifts}

    def responsible(self, step: int) -> Lift | None:
        """The lift that changed ``step``'s lines (the latest lift at or before it), if any."""
        return next((lift for lift in reversed(self.lifts) if lift.step <= step), None)


def plan_lifts(steps: Iterable[Any], start: Sequence[float], scene: Any, clearance: float) -> LiftPlan:
    """The lifts that make every carried move clear the walls by ``clearance`` (m); raises
    :class:`CannotLift` naming the step when none does, or when a raised release would miss the bin."""
    lifts: list[Lift] = []
    releases: list[RaisedRelease] = []

    def lift_of(k: int, rec: Any, before: Any, here: Point, raised: float) -> float:
        def gap(mm: int) -> Any:
            return carried_gap(legs_of(here, raised, rec.gripper, mm), before, scene, clearance)

        unraised = gap(0)
        if not is_short(unraised, clearance):
            return 0.0
        struck = carried_gap(legs_of(here, raised, rec.gripper, 0), before, scene, 0.0)
        if is_short(struck, 0.0):  # the object itself overlaps a wall below its top: the simulator's hit the bin
            raise CannotLift(
                f"step {k} ({rec.label}) carries the object's base {-struck[0] * 1000:.1f} mm below the bin wall's top "
                "where it overlaps the wall: the simulator's object struck the bin there, and a lift would change the "
                "episode"
            )
        highest = gap(MAX_LIFT_MM)
        if is_short(highest, clearance):  # it starts low beside a wall: rising straight up from there cannot help
            x, y, z = highest[1]
            raise CannotLift(
                f"step {k} ({rec.label}) starts with the object's base at ({x:.3f}, {y:.3f}, {z:.3f}) m, beside the "
                f"bin's wall and below its top + {clearance * 1000:g} mm, so no lift can clear the wall"
            )
        lo, hi = 0, MAX_LIFT_MM  # gap(lo) is short, gap(hi) is not
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if is_short(gap(mid), clearance) else (lo, mid)
        lifts.append(Lift(k, rec.label, hi, unraised[0]))
        return float(hi)

    for path in step_paths(steps, start, lift_of):
        if path.raised <= 0 or path.before is None:
            continue
        if path.rec.label == "disengage":
            releases.append(_raised_release(path.step, path.before, path.raised, scene, lifts[-1], clearance))
        elif path.rec.label == "engage" and not path.before.holding:  # a grasp made higher than it was learned
            lift = lifts[-1]
            raise CannotLift(
                f"step {lift.step} ({lift.label}) needs a lift of {lift.mm} mm to clear the bin wall by "
                f"{clearance * 1000:g} mm, but the grasp at step {path.step} would then close "
                f"{path.raised * 1000:.1f} mm higher than in the simulator"
            )
    return LiftPlan(tuple(lifts), tuple(releases))


def _raised_release(step: int, held: Any, raised: float, scene: Any, lift: Lift, clearance: float) -> RaisedRelease:
    """The release at ``step``, ``raised`` m higher than recorded, if the object still drops into the bin."""
    spare = -1.0
    if held.holding and held.object is not None:
        x, y = held.object[0], held.object[1]
        spare = opening_spare(x, y, scene.object.radius, scene.bin, held.bin)
    if spare <= 0:
        raise CannotLift(
            f"step {lift.step} ({lift.label}) needs a lift of {lift.mm} mm to clear the bin wall by "
            f"{clearance * 1000:g} mm, but the release at step {step} is then {raised * 1000:.1f} mm higher where the "
            "object is not wholly over the bin's opening, so it would land elsewhere than in the simulator"
        )
    return RaisedRelease(step, raised * 1000.0, spare)
