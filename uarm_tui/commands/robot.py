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
from uarm_tui.robot.config import FEED_RANGE
from uarm_tui.robot.serial_link import BAUD_RATES  # light: pyserial itself is imported only to send
from uarm_tui.robot.written import mm
from uarm_tui.settings import Range
from uarm_tui.width import columns, say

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
    from uarm_tui.errors import UarmError
    from uarm_tui.robot.config import load_robot
    from uarm_tui.robot.gcode import UNSPLIT_WARNING, build_program

    if args.replay is not None and args.table is not None:
        raise UarmError("give either a REPLAY file or --table, not both")
    cfg = load_robot(args.config)
    if args.feed is not None:
        cfg = dataclasses.replace(cfg, feed_rate=args.feed)
    episode = _episode(args)
    program = build_program(episode.steps, episode.start, cfg)
    _refuse_unreachable(program.lines, cfg, "refused, nothing sent", episode.source)
    plan = _plan_lifts(episode, cfg)
    if plan.lifts:
        program = build_program(episode.steps, episode.start, cfg, plan.by_step())
        _refuse_lift_out_of_reach(program, plan, cfg, episode.source)
    notes = _lift_notes(plan, cfg)
    program, park_note = _park(program, episode, cfg, args.park)
    if args.gcode:
        for note in notes:  # the program alone on stdout, as it would be sent; what changed on stderr
            say(f"uarm-tui: {note}", file=sys.stderr)
        print(UNSPLIT_WARNING)  # a comment, which the firmware ignores
        sys.stdout.write(program.text)
        return 0
    if args.port is None:
        _print_listing(program, episode, cfg, notes, park_note)
        return 0
    for note in notes:
        say(note, flush=True)
    return _send(program, args, cfg)


def _park(program: Any, episode: Any, cfg: Any, wanted: bool) -> tuple[Any, str]:
    """The program with the park at its end (unless ``--no-park``, or the object is still held: the park
    would carry it along a path nobody checked), and a sentence saying which."""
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
    _refuse_unreachable(
        added, cfg, "refused, nothing sent: the park after the last step fails (--no-park leaves the arm where the "
        "episode ends)", episode.source,
    )
    first, safe = len(program.lines) + 1, max(line.arm.z for line in added)
    return parked, (
        f"lines {first}-{len(parked.lines)} take the arm from the last target straight up to Z={mm(safe)}, across "
        "to above the start pose and down to it, where every run starts"
    )


def _plan_lifts(episode: Any, cfg: Any) -> Any:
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


def _refuse_lift_out_of_reach(program: Any, plan: Any, cfg: Any, where: Any) -> None:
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


def _lift_notes(plan: Any, cfg: Any) -> list[str]:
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


def _refuse_unreachable(lines: Any, cfg: Any, what: str, where: Any) -> None:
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


@dataclasses.dataclass(frozen=True)
class _Episode:
    """The step records to run, where the gripper starts, and what to call them."""

    steps: Any
    start: Any
    scene: Any
    source: Path
    summary: str
    success: bool


def _episode(args: argparse.Namespace) -> _Episode:
    if args.replay is not None:
        from uarm_tui.replay.format import load_replay

        replay = load_replay(args.replay)
        o = replay.outcome
        h = replay.header
        summary = (
            f"{o['actions']} actions, {_outcome(o['success'], o['truncated'])}, return {o['return']:+g} "
            f"(agent {h['agent']}, seed {h['seed']}, episode {h['episode']:,})"
        )
        return _Episode(replay.steps, replay.scene.start, replay.scene, Path(args.replay), summary, bool(o["success"]))
    return _greedy_episode(args.table)


def _greedy_episode(table: Path | None) -> _Episode:
    """The table's greedy episode, run in a fresh simulator of the table's scene (as ``test`` does)."""
    import random

    from uarm_tui.commands.common import default_table
    from uarm_tui.learn.agents import make_agent
    from uarm_tui.learn.episode import run_episode
    from uarm_tui.learn.storage import load_table
    from uarm_tui.sim.env import PickPlaceEnv

    path = table if table is not None else default_table()
    loaded = load_table(path)
    env = PickPlaceEnv(loaded.scene)
    agent = make_agent("qlearning", loaded.values, loaded.learn)
    r = run_episode(env, agent, 0, 0.0, random.Random(0), learn=False, greedy=True, record=True)
    summary = f"greedy episode: {r.actions} actions, {_outcome(r.success, r.truncated)}, return {r.reward:+g}"
    return _Episode(r.steps, loaded.scene.start, loaded.scene, Path(path), summary, bool(r.success))


def _outcome(success: bool, truncated: bool) -> str:
    return "success" if success else ("truncated" if truncated else "failure")


def _point(p: Any, digits: int) -> str:
    return "(" + ", ".join(f"{v:.{digits}f}" for v in p) + ")"


def _print_listing(program: Any, episode: _Episode, cfg: Any, notes: list[str], park_note: str) -> None:
    """The program with, per line, its step, action and target in both frames; then the reach margins."""
    from uarm_tui.robot.gcode import START_POSE, mm
    from uarm_tui.robot.reach import LEVEL_TOLERANCE, joint_path_deviation, margin_of, sent_point, slack

    say(f"{episode.source}: {episode.summary}")
    say(
        f"frame: arm base at ({cfg.base_x:.3f}, {cfg.base_y:.3f}) m facing {cfg.rotation:g}°, "
        f"tool offset {cfg.tool_offset:g} mm, feed F{mm(cfg.feed_rate)} (joint-space rate), firmware {cfg.firmware}"
    )
    rows = [("line", "step", "action", "scene (m)", "arm (mm)", "G-code")]
    for i, line in enumerate(program.lines, start=1):
        scene = "" if line.scene is None else _point(line.scene, 3)
        arm = "" if line.arm is None else _point(line.arm, 1)
        rows.append((str(i), str(line.step), line.what, scene, arm, line.text))
    for text in _listing_lines(rows, columns(sys.stdout)):
        print(text)
    moves = program.moves()
    closest = min(moves, key=lambda m: slack(sent_point(m.arm), cfg))
    releases = "every firmware 4.1 to 4.10" if cfg.firmware == "any" else f"firmware {cfg.firmware}"
    say(
        f"reach: all {len(moves)} G0 targets, as sent, inside the Swift Pro's joint limits ({releases}) with at least "
        f"{margin_of(cfg):g}° to spare (closest: {slack(sent_point(closest.arm), cfg):.1f}°, step {closest.step}), "
        f"neither arm within {LEVEL_TOLERANCE:g}° of level"
    )
    if len(moves) > 1:
        worst = max(joint_path_deviation(a.arm, b.arm, cfg) for a, b in zip(moves, moves[1:]))
        say(f"paths: G0 turns the joints together, so a move strays up to {worst:.1f} mm from the simulator's straight line")
    for note in notes:
        say(f"lift: {note}")
    say(f"carry: every carried move keeps the object at least {cfg.clearance:g} mm clear of the bin's walls")
    first = next(i for i, line in enumerate(program.lines, start=1) if line.what == START_POSE)
    say(
        f"start: when sending, the arm's pose is asked first (P2220); line {first}'s single G0 then becomes a straight "
        "rise to (at least) the start pose's height, a level crossing and a straight descent"
    )
    say(f"park: {park_note}")
    if not episode.success:
        say("note: this episode did not succeed in the simulator; the arm would repeat its mistake")
    say("nothing sent: --gcode prints only the program, --port DEVICE sends it")


def _listing_lines(rows: list[tuple[str, ...]], width: int | None) -> list[str]:
    """The listing's columns, side by side; where that is wider than ``width`` (a terminal
    of 80 columns), each line's two frames go on a line of their own below it, so no cell is cut."""
    def lay(table: list[tuple[str, ...]]) -> list[str]:
        widths = [max(len(r[c]) for r in table) for c in range(len(table[0]))]
        return ["  ".join(cell.rjust(w) if c < 2 else cell.ljust(w) for c, (cell, w) in enumerate(zip(r, widths))).rstrip()
                for r in table]

    wide = lay(rows)
    if width is None or max(map(len, wide)) <= width:
        return wide
    narrow = lay([(r[0], r[1], r[2], r[5]) for r in rows])
    indent = " " * (len(rows[0][0]) + 2)  # under the step column
    out = []
    if max(map(len, narrow)) > width:  # narrower still: the G-code joins the frames on the line below
        for r, text in zip(rows, lay([(r[0], r[1], r[2]) for r in rows])):
            out.append(text)
            below = ", ".join(c for c in (r[5], r[3], r[4]) if c)
            out.append(f"{indent}{'G-code, scene (m), arm (mm)' if r is rows[0] else below}")
        return out
    for r, text in zip(rows, narrow):
        out.append(text)
        if r is rows[0]:
            out.append(f"{indent}scene (m), arm (mm)")
        elif r[3] or r[4]:
            out.append(f"{indent}{r[3]}, {r[4]}")
    return out


def _send(program: Any, args: argparse.Namespace, cfg: Any) -> int:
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
    _refuse_unreachable(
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
