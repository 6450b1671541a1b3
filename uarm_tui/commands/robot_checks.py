"""``uarm-tui robot``'s checks before anything is sent: the arm's reach, and lifts that clear the bin's walls.

Each refusal is one line naming the step and the file (docs/robot.md)."""

from __future__ import annotations

from typing import Any


def plan_lifts_for(episode: Any, cfg: Any) -> Any:
    """The lifts the carried moves need to clear the bin's walls by ``[robot] clearance`` (none if they all do);
    a one-line refusal when lifting is off or cannot help."""
    from uarm_tui.errors import UarmError
    from uarm_tui.robot.clearance import first_shortfall
    from uarm_tui.robot.lift import CannotLift, LiftPlan, plan_lifts

    clearance = cfg.clearance / 1000.0
    short = first_shortfall(episode.steps, episode.start, episode.scene, clearance)
    if short is None:
        return LiftPlan((), ())
    if not cfg.lift:
        x, y, z = short.where
        raise UarmError(
            f"refused, nothing sent: step {short.step} ({short.label}) carries the object's base {short.gap * 1000:.1f} mm "
            f"over the bin wall's top (at ({x:.3f}, {y:.3f}, {z:.3f}) m), less than [robot] clearance = "
            f"{cfg.clearance:g} mm ([robot] lift = false)",
            episode.source,
        )
    try:
        plan = plan_lifts(episode.steps, episode.start, episode.scene, clearance)
    except CannotLift as exc:
        raise UarmError(f"refused, nothing sent: {exc}", episode.source) from None
    left = first_shortfall(episode.steps, episode.start, episode.scene, clearance, plan.by_step())
    if left is not None:  # the lifted path is the program's path: this cannot happen, and is never sent if it does
        raise UarmError(f"refused, nothing sent: step {left.step} still misses the clearance after lifting", episode.source)
    return plan


def refuse_lift_out_of_reach(program: Any, plan: Any, cfg: Any, where: Any) -> None:
    """The raised program's reach: its first line out of reach refuses the lift that put it there."""
    from uarm_tui.errors import UarmError
    from uarm_tui.robot.reach import first_unreachable

    bad = first_unreachable(program.lines, cfg)
    if bad is None:
        return
    line, problem = bad
    lift, a = plan.responsible(line.step), line.arm
    raise UarmError(
        f"refused, nothing sent: step {lift.step} ({lift.label}) needs a lift of {lift.mm} mm to clear the bin wall by "
        f"{cfg.clearance:g} mm, but then step {line.step} ({line.what}) goes to X={a.x:.1f} Y={a.y:.1f} Z={a.z:.1f} mm, "
        f"out of the Swift Pro's reach: {problem}",
        where,
    )


def lift_notes(plan: Any, cfg: Any) -> list[str]:
    """One sentence per lift and per raised release, as the listing, --gcode and --port state them."""
    notes = [
        f"step {lift.step}: lifted {lift.mm:.1f} mm to clear the bin wall by {cfg.clearance:g} mm "
        f"(the learned move passes {lift.gap * 1000:.1f} mm over its top)"
        for lift in plan.lifts
    ]
    notes += [
        f"step {r.step}: releases {r.mm:.1f} mm higher than the simulator, with the object wholly over the bin's "
        f"opening ({r.spare * 1000:.1f} mm inside its walls)"
        for r in plan.releases
    ]
    return notes


def refuse_unreachable(lines: Any, cfg: Any, what: str, where: Any) -> None:
    """A one-line error naming the first line out of the arm's reach, if any."""
    from uarm_tui.errors import UarmError
    from uarm_tui.robot.reach import first_unreachable

    bad = first_unreachable(lines, cfg)
    if bad is not None:
        line, problem = bad
        a = line.arm
        raise UarmError(
            f"{what}: step {line.step} ({line.what}) goes to X={a.x:.1f} Y={a.y:.1f} Z={a.z:.1f} mm, "
            f"out of the Swift Pro's reach: {problem}",
            where,
        )
