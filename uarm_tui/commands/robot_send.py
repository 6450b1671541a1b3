"""``uarm-tui robot --port``: send the checked program over serial, one line per ``ok``; Ctrl-C stops the arm."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from uarm_tui.commands.robot_checks import refuse_unreachable
from uarm_tui.width import say


def send(program: Any, args: argparse.Namespace, cfg: Any) -> int:
    """Open the port, wait for the arm's banner, check its firmware and work mode, query its pose, send
    the program with a safe approach from that pose; Ctrl-C sends the stop command."""
    from uarm_tui.errors import UarmError
    from uarm_tui.robot.serial_link import STOP_WAIT, Link, Progress, import_serial, open_port

    import_serial()  # a missing pyserial is reported before anything else
    port = open_port(args.port, args.baud)
    progress: Any = None
    lines: Any = ()
    stoppable = False
    try:
        link = Link(port, args.port)
        try:
            banner = link.startup(args.startup_wait)
            stoppable = _check_banner(banner, cfg, args.port)
            here = link.pose(args.timeout)
            lines = _with_approach(program, here, cfg, args.port)
            total = len(lines)
            progress = Progress(total)

            def report(i: int) -> None:
                line = lines[i]
                say(f"{i + 1:>{len(str(total))}}/{total} ok  {line.text:<34} step {line.step}: {line.what}", flush=True)

            say(
                f"sending {total} lines to {args.port} at {args.baud} baud (firmware {banner.version}, work mode "
                f"{banner.work_mode}; the arm is at X={here[0]:g} Y={here[1]:g} Z={here[2]:g}; up to {args.timeout:g} s "
                "for each ok)",
                flush=True,
            )
            link.send_program([line.text for line in lines], timeout=args.timeout, progress=progress, on_ok=report)
        except UarmError as exc:
            if progress is None:  # before the program: nothing was sent that moves the arm
                raise
            stop = _stop(link, progress, stoppable, min(STOP_WAIT, args.timeout))  # a late ok meanwhile counts
            done = f"; {progress.acknowledged} of {progress.total} lines were acknowledged"
            raise UarmError(f"{exc.problem}{done}; {stop}", exc.where) from None
        except KeyboardInterrupt:
            stop = _stop(link, progress, stoppable)
            say(f"uarm-tui: interrupted: {_stopped(progress, lines, stop)}", file=sys.stderr, flush=True)
            return 130
    finally:
        port.close()
    say(f"done: all {total} lines acknowledged", flush=True)
    return 0


def _check_banner(banner: Any, cfg: Any, where: str) -> bool:
    """Refuse an arm whose firmware or work mode the program was not checked for; True if it has a stop command."""
    from uarm_tui.errors import UarmError
    from uarm_tui.robot.firmware import ANY, has_stop_command, model_of, version_tuple

    try:
        arm = model_of(banner.version)
    except ValueError:
        raise UarmError(
            f"the arm runs firmware {banner.version!r}; uarm-tui knows the Swift Pro firmware 4.1 to 4.10 only "
            "(docs/robot.md)", where,
        ) from None
    if cfg.firmware != ANY and model_of(cfg.firmware) != arm:
        raise UarmError(
            f"the arm runs firmware {banner.version}, but the reach check assumed [robot] firmware = "
            f'"{cfg.firmware}" (other joint limits): set firmware = "any" or the arm\'s release; nothing was moved',
            where,
        )
    if banner.work_mode != 0:
        raise UarmError(
            f"the arm is in work mode {banner.work_mode}, but the program assumes work mode 0 (the firmware's default "
            f"end-effector offsets, {cfg.effector_front:g} mm ahead and {cfg.effector_height:g} mm below the wrist): "
            "switch it with M2400 S0 (uArm Studio, or a serial terminal); nothing was moved",
            where,
        )
    return has_stop_command(version_tuple(banner.version) or ())


def _with_approach(program: Any, here: Any, cfg: Any, where: str) -> Any:
    """The program's lines as sent: the approach from the queried pose instead of the single start G0."""
    from uarm_tui.robot.gcode import approach

    lines = approach(here, program, cfg).lines
    start = next(k for k, line in enumerate(lines) if line.arm is not None)
    approach_lines = [line for line in lines[start:] if line.step == 0]
    refuse_unreachable(
        approach_lines, cfg, f"refused, nothing moved: the arm is at X={here[0]:g} Y={here[1]:g} Z={here[2]:g} (P2220), "
        "and the approach from there fails", where,
    )
    return lines


def _stop(link: Any, progress: Any, stoppable: bool, wait: float | None = None) -> str:
    """After Ctrl-C, an error or a timeout: the stop command if a line may be running, and what became of it
    (waiting up to ``wait`` s for its ok; the stop command's own wait if None)."""
    if progress is None or (progress.in_flight is None and progress.acknowledged == 0):
        return "nothing was moving"
    if not stoppable:
        return "this firmware has no stop command (S1000 came with 4.5.0): switch the arm off to stop it at once"
    return link.stop(progress) if wait is None else link.stop(progress, wait)


def _stopped(progress: Any, lines: Any, stop: str) -> str:
    """Which step was last acknowledged, and which one may still be running."""
    if progress is None:
        return f"stopped before sending the program; {stop}"
    n = progress.acknowledged
    last = "no line was acknowledged" if n == 0 else (
        f"the last acknowledged was line {n}/{progress.total} ({lines[n - 1].text}; step {lines[n - 1].step}: {lines[n - 1].what})"
    )
    running = ""
    if progress.in_flight is not None:
        k = progress.in_flight
        running = f"; line {k + 1} ({lines[k].text}) had been sent"
    return f"stopped sending; {stop}; {last}{running}"
