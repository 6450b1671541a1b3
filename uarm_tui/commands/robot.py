"""``uarm-tui robot``: run a learned episode on a real uArm Swift Pro.

Turns a replay (or a table's greedy episode) into the arm's serial G-code,
checks every target against the Swift Pro's reach and every carried move
against the bin's walls (lifting a carry that passes too close, just enough,
within reach; ``[robot] lift``), and either lists the program (default), prints it bare
(``--gcode``) or sends it over USB serial (``--port``): after the arm's start-up
banner and a query of its pose, one line at a time, waiting for each ``ok``.
Nothing is sent, and the port is never opened, unless every check passes.
docs/robot.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from uarm_tui.commands.common import number_type
from uarm_tui.commands.robot_layout import mm_pair
from uarm_tui.robot.config import FEED_RANGE
from uarm_tui.robot.serial_link import BAUD_RATES  # light: pyserial itself is imported only to send
from uarm_tui.robot.written import mm
from uarm_tui.settings import Range
from uarm_tui.width import say

TIMEOUT_RANGE = Range(0.0, 600.0, lo_open=True)  # seconds to wait for each ok
BAUD_RANGE = Range(min(BAUD_RATES), max(BAUD_RATES))
STARTUP_RANGE = Range(0.0, 60.0, lo_open=True)  # seconds the arm's board may take to print its banner
DEFAULT_TIMEOUT = 30.0
DEFAULT_STARTUP_WAIT = 10.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "robot",
        help="turn an episode into uArm Swift Pro G-code; list it, print it or send it over serial",
        description="Turn a replay (or the greedy episode of a table) into uArm Swift Pro G-code: G0 per move "
        "(mm in the arm's base frame, the [robot] table of --config), M2232 V1 / V0 to close / open the gripper. "
        "Every target is checked against the arm's reach first, and every carried move against the bin's walls "
        "([robot] clearance): a carried move too close to them is lifted by the smallest whole mm that clears them "
        "([robot] lift), and a program that still fails is refused and nothing is sent. Without --gcode or --port "
        "it lists the program and sends nothing.",
    )
    p.add_argument("replay", nargs="?", type=Path, metavar="REPLAY.jsonl", help="the episode to run (a replay file)")
    p.add_argument(
        "--table", type=Path, metavar="PATH",
        help="run this table's greedy episode instead of a replay (default, when no REPLAY is given: "
        "saved_tables/default.npz if present, else the packaged default table)",
    )
    p.add_argument(
        "--object", type=mm_pair, metavar="X,Y",
        help="with --bin: run the table's greedy episode with the object standing here, mm in the arm's base frame "
        "as measured on the table (+X ahead of the arm, +Y to its left); refused in one line unless the table's scene "
        "can hold the layout and the episode succeeds (docs/robot.md, \"A layout you measured\")",
    )
    p.add_argument("--bin", type=mm_pair, metavar="X,Y", help="with --object: the bin's centre, mm in the arm's base frame")
    p.add_argument(
        "--config", type=Path, metavar="FILE.toml",
        help="settings file; its [robot] table places the arm in the scene (base_x, base_y, rotation, tool_offset, "
        "feed_rate, ...: docs/robot.md); unknown tables or keys are errors",
    )
    p.add_argument(
        "--feed", type=_feed_type, metavar="RATE",
        help=f"the feed rate of every G0 instead of [robot] feed_rate (a joint-space rate, docs/robot.md), in "
        f"{FEED_RANGE} and printed above F0; a low one (e.g. 20) for a cautious first run",
    )
    p.add_argument(
        "--no-park", dest="park", action="store_false",
        help="leave the arm where the episode ends; by default it parks at the start pose (straight up, across, "
        "down) after the last step, unless it still holds the object",
    )
    out = p.add_mutually_exclusive_group()
    out.add_argument(
        "--gcode", action="store_true",
        help="print only the program, one command per line, and send nothing (a lift is stated on stderr)",
    )
    out.add_argument("--port", metavar="DEVICE", help="send the program to the arm on this serial port, e.g. /dev/ttyACM0")
    p.add_argument(
        "--baud", type=number_type("--baud", BAUD_RANGE, True), choices=BAUD_RATES, default=115200, metavar="N",
        help=f"serial speed in {BAUD_RANGE}, one of {', '.join(map(str, BAUD_RATES))}; the Swift Pro talks at 115200 (default)",
    )
    p.add_argument(
        "--timeout", type=number_type("--timeout", TIMEOUT_RANGE, False), default=DEFAULT_TIMEOUT, metavar="SECONDS",
        help=f"how long to wait for each line's ok (the arm answers a move when it has finished it); "
        f"in {TIMEOUT_RANGE}, default {DEFAULT_TIMEOUT:g}",
    )
    p.add_argument(
        "--startup-wait", type=number_type("--startup-wait", STARTUP_RANGE, False), default=DEFAULT_STARTUP_WAIT,
        metavar="SECONDS",
        help=f"longest wait, after opening the port, for the arm's start-up banner (its '@1'); the board restarts "
        f"when the port opens; in {STARTUP_RANGE}, default {DEFAULT_STARTUP_WAIT:g}",
    )
    p.set_defaults(run=run)


def _feed_type(text: str) -> float:
    """``--feed``: a number in the feed rate's range that does not print as ``F0``."""
    from uarm_tui.robot.config import feed_problem

    value = number_type("--feed", FEED_RANGE, False)(text)
    problem = feed_problem(value)
    if problem is not None:
        raise argparse.ArgumentTypeError(problem)
    return value


def run(args: argparse.Namespace) -> int:
    from uarm_tui.commands.robot_checks import lift_notes, plan_lifts_for, refuse_lift_out_of_reach, refuse_unreachable
    from uarm_tui.commands.robot_episode import episode_of
    from uarm_tui.commands.robot_layout import measured_of
    from uarm_tui.commands.robot_listing import print_listing
    from uarm_tui.commands.robot_send import send
    from uarm_tui.errors import UarmError
    from uarm_tui.robot.config import load_robot
    from uarm_tui.robot.gcode import UNSPLIT_WARNING, build_program

    if args.replay is not None and args.table is not None:
        raise UarmError("give either a REPLAY file or --table, not both")
    cfg = load_robot(args.config)
    if args.feed is not None:
        cfg = dataclasses.replace(cfg, feed_rate=args.feed)
    episode = episode_of(args, measured_of(args, cfg))
    program = build_program(episode.steps, episode.start, cfg)
    refuse_unreachable(program.lines, cfg, "refused, nothing sent", episode.source)
    plan = plan_lifts_for(episode, cfg)
    if plan.lifts:
        program = build_program(episode.steps, episode.start, cfg, plan.by_step())
        refuse_lift_out_of_reach(program, plan, cfg, episode.source)
    notes = lift_notes(plan, cfg)
    program, park_note = _park(program, episode, cfg, args.park)
    if args.gcode:
        for note in notes:  # the program alone on stdout, as it would be sent; what changed on stderr
            say(f"uarm-tui: {note}", file=sys.stderr)
        print(UNSPLIT_WARNING)  # a comment, which the firmware ignores
        sys.stdout.write(program.text)
        return 0
    if args.port is None:
        print_listing(program, episode, cfg, notes, park_note)
        return 0
    for note in notes:
        say(note, flush=True)
    return send(program, args, cfg)


def _park(program: Any, episode: Any, cfg: Any, wanted: bool) -> tuple[Any, str]:
    """The program with the park at its end (unless ``--no-park``, or the object is still held: the park
    would carry it along a path nobody checked), and a sentence saying which."""
    from uarm_tui.commands.robot_checks import refuse_unreachable
    from uarm_tui.robot.gcode import park

    if not wanted:
        return program, "none (--no-park): the arm stays where the episode ends"
    if not episode.steps:
        return program, "none needed: the program ends at the start pose"
    if getattr(episode.steps[-1], "holding", False):
        return program, "none: the episode ends holding the object, and the park would carry it along an unchecked path"
    parked = park(program, cfg)
    added = parked.lines[len(program.lines):]
    if not added:
        return program, "none needed: the program ends at the start pose"
    refuse_unreachable(
        added, cfg, "refused, nothing sent: the park after the last step fails (--no-park leaves the arm where the "
        "episode ends)", episode.source,
    )
    first, safe = len(program.lines) + 1, max(line.arm.z for line in added)
    return parked, (
        f"lines {first}-{len(parked.lines)} take the arm from the last target straight up to Z={mm(safe)}, across "
        "to above the start pose and down to it, where every run starts"
    )
