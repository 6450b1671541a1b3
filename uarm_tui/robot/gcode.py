"""An episode as a uArm Swift Pro program: ``G0`` per move, ``M2232`` for the gripper.

The program starts where the simulator starts (gripper open, at the scene's
start pose), then has one command per action: a move becomes
``G0 X.. Y.. Z.. F..`` to where the simulator's gripper ended the move, and
engage / disengage become ``M2232 V1`` / ``M2232 V0`` followed by a short
``G2004 P..`` pause while the gripper closes or opens. Works from any episode's
step records (a replay's, or a fresh greedy run's), whatever the action set:
only the labels ``engage`` and ``disengage`` are special, anything else is a move.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Mapping, Sequence

from uarm_tui.robot.config import RobotConfig
from uarm_tui.robot.path import step_paths
from uarm_tui.robot.transform import ArmPoint, to_arm, to_scene
from uarm_tui.robot.written import mm

CLOSE, OPEN = "M2232 V1", "M2232 V0"  # the Swift Pro gripper: V1 closes (grabs), V0 opens
# The first line of --gcode. The firmware ignores a line that starts with none of $ # G M P S (receive_cmd_line,
# src/uarm_protocol.c), so the program can still be pasted whole into a serial terminal.
# Comment lines of at most 78 characters, so the program reads whole in an 80-column terminal.
UNSPLIT_WARNING = "\n".join((
    "; uarm-tui: the first G0 goes to the start pose in one unsplit move from",
    "; wherever the arm is, its joints turning together: move the arm above the",
    "; start pose first (--port asks its pose and goes straight up, across, down)",
))


@dataclasses.dataclass(frozen=True)
class ProgramLine:
    """One command, and which episode step it belongs to (0: getting to the start pose)."""

    text: str
    step: int
    what: str
    scene: tuple[float, float, float] | None = None  # a move's target in the scene, m
    arm: ArmPoint | None = None  # ... and in the arm's frame, mm


@dataclasses.dataclass(frozen=True)
class Program:
    lines: tuple[ProgramLine, ...]

    @property
    def text(self) -> str:
        """The bare program, one command per line, as sent (without line numbers)."""
        return "".join(line.text + "\n" for line in self.lines)

    def moves(self) -> list[ProgramLine]:
        return [line for line in self.lines if line.arm is not None]


def move_line(p: ArmPoint, cfg: RobotConfig) -> str:
    return f"G0 X{mm(p.x)} Y{mm(p.y)} Z{mm(p.z)} F{mm(cfg.feed_rate)}"


def _grip(text: str, step: int, what: str, cfg: RobotConfig) -> list[ProgramLine]:
    lines = [ProgramLine(text, step, what)]
    if cfg.grip_wait > 0:
        lines.append(ProgramLine(f"G2004 P{round(cfg.grip_wait)}", step, "(wait for the gripper)"))
    return lines


def _moves(src: Sequence[float] | None, dst: Sequence[float], step: int, what: str, cfg: RobotConfig) -> list[ProgramLine]:
    """G0 lines from ``src`` to ``dst`` (scene points), split into pieces of at most ``max_segment`` mm.

    The firmware turns the joints together along one G0, so the effector bends
    away from the straight line; short pieces keep it close to the line the
    simulator moved along. The first move (from wherever the arm is) is one line
    here; :func:`approach` replaces it when the arm's pose is known."""
    end = (float(dst[0]), float(dst[1]), float(dst[2]))
    pieces = 1
    if src is not None and cfg.max_segment > 0:
        pieces = max(1, math.ceil(math.dist(to_arm(src, cfg), to_arm(end, cfg)) / cfg.max_segment - 1e-9))
    lines = []
    for i in range(1, pieces + 1):
        t = i / pieces
        scene = end if i == pieces else tuple(a + (b - a) * t for a, b in zip(src, end))  # type: ignore[arg-type]
        arm = to_arm(scene, cfg)
        label = what if pieces == 1 else f"{what} [{i}/{pieces}]"
        lines.append(ProgramLine(move_line(arm, cfg), step, label, scene, arm))  # type: ignore[arg-type]
    return lines


def build_program(
    steps: Iterable[Any], start: Sequence[float], cfg: RobotConfig, lifts: Mapping[int, float] | None = None,
) -> Program:
    """The program of an episode: ``steps`` are step records (``label``, ``gripper``); ``lifts`` raise
    carried moves by whole mm (:mod:`uarm_tui.robot.lift`), each rising straight up first."""
    lines = _grip(OPEN, 0, "start: open the gripper", cfg)
    lines += _moves(None, start, 0, START_POSE, cfg)
    for path in step_paths(steps, start, lifts):
        k, label = path.step, path.rec.label
        if label == "engage":
            lines += _grip(CLOSE, k, label, cfg)
        elif label == "disengage":
            lines += _grip(OPEN, k, label, cfg)
        for leg in path.legs:
            if leg.rise:
                what = f"lift: straight up {mm((leg.end[2] - leg.start[2]) * 1000.0)} mm"
            else:
                what = label if path.lift == 0 else f"{label} lifted {mm(path.lift)} mm"
            lines += _moves(leg.start, leg.end, k, what, cfg)
    return Program(tuple(lines))


START_POSE = "start pose"
PARK = "park"


def _route(here: ArmPoint, to: ArmPoint, step: int, name: str, cfg: RobotConfig) -> list[ProgramLine]:
    """From ``here`` to ``to`` (mm in the arm's frame) along three straight lines, split as every move is:
    straight up to the safe height (``to``'s Z, or ``here``'s if higher), level to above ``to``, straight down.

    One ``G0`` between two poses would swing the gripper through the scene (the joints turn together);
    the route keeps it above the start pose's height wherever it crosses."""
    safe = max(here.z, to.z)
    corners = [here, ArmPoint(here.x, here.y, safe), ArmPoint(to.x, to.y, safe), to]
    labels = (f"{name}: up to Z={mm(safe)}", f"{name}: across, above the start", f"{name}: down to the start")
    lines: list[ProgramLine] = []
    for a, b, what in zip(corners, corners[1:], labels):
        if math.dist(a, b) > 0.01:
            lines += _moves(to_scene(a, cfg), to_scene(b, cfg), step, what, cfg)
    return lines


def approach(current: Sequence[float], program: Program, cfg: RobotConfig) -> Program:
    """``program`` with its single ``G0`` to the start pose replaced by a safe approach from ``current``
    (the arm's pose, mm in its frame, as ``P2220`` reports it): straight up, across, down (:func:`_route`)."""
    i, start = next((k, line) for k, line in enumerate(program.lines) if line.what == START_POSE)
    lines = _route(ArmPoint(*(float(v) for v in current)), start.arm, 0, "approach", cfg)  # type: ignore[arg-type]
    if not lines or math.dist(lines[-1].arm, start.arm) > 1e-6:  # type: ignore[arg-type]
        lines.append(start)
    return Program(program.lines[:i] + tuple(lines) + program.lines[i + 1:])


def park(program: Program, cfg: RobotConfig) -> Program:
    """``program`` ending at the start pose, the documented safe pose above the scene: from the last target
    straight up to its height, across, and down (:func:`_route`); the lines count as the last step's."""
    start = next(line for line in program.lines if line.what == START_POSE)
    last = program.moves()[-1]
    lines = _route(last.arm, start.arm, program.lines[-1].step, PARK, cfg)  # type: ignore[arg-type]
    if lines:  # end exactly where the program started, not at its round trip through the scene's frame
        lines[-1] = dataclasses.replace(lines[-1], text=start.text, scene=start.scene, arm=start.arm)
    return Program(program.lines + tuple(lines))
