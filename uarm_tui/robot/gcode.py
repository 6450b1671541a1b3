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


def approach(current: Sequence[float], program: Program, cfg: RobotConfig) -> Program:
    """``program`` with its single ``G0`` to the start pose replaced by a safe approach from ``current``
    (the arm's pose, mm in its frame, as ``P2220`` reports it).

    From an unknown pose one ``G0`` would swing the gripper through the scene (the
    joints turn together), so the arm first rises straight up to the safe height
    (the start pose's Z, or where it already is if higher), crosses at that height
    to above the start pose, and comes straight down to it: three straight lines,
    split as every move is."""
    i, start = next((k, line) for k, line in enumerate(program.lines) if line.what == START_POSE)
    here = ArmPoint(*(float(v) for v in current))
    safe = max(here.z, start.arm.z)  # type: ignore[union-attr]
    corners = [here, ArmPoint(here.x, here.y, safe), ArmPoint(start.arm.x, start.arm.y, safe), start.arm]  # type: ignore[union-attr]
    labels = (f"approach: straight up to Z={mm(safe)}", "approach: across to above the start pose", "approach: down to the start pose")
    lines: list[ProgramLine] = []
    for a, b, what in zip(corners, corners[1:], labels):
        if math.dist(a, b) > 0.01:
            lines += _moves(to_scene(a, cfg), to_scene(b, cfg), 0, what, cfg)
    if not lines or math.dist(lines[-1].arm, start.arm) > 1e-6:  # type: ignore[arg-type]
        lines.append(start)
    return Program(program.lines[:i] + tuple(lines) + program.lines[i + 1:])
