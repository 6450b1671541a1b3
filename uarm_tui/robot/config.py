"""The ``[robot]`` table: where the arm stands in the scene, and how it moves.

Scene coordinates are metres with z up from the floor (the table the arm stands
on); the arm's base frame is millimetres with +X pointing forward from the base,
as the Swift Pro firmware's ``G0`` takes them. Defaults put the report's active
space (x -0.32..-0.20, y -0.12..-0.06, z 0..0.14 m) straight in front of the arm,
150-270 mm out, where the Swift Pro reaches every point (docs/robot.md).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping

from uarm_tui.robot.firmware import ANY, RELEASES
from uarm_tui.robot.written import as_sent, mm
from uarm_tui.settings import Choice, Range, build, config_table, register_table, setting, to_mapping, validate_ranges

SCENE_SPAN = Range(-10.0, 10.0)  # metres: any sane table
ANGLE = Range(-180.0, 180.0)
OFFSET_MM = Range(-200.0, 200.0)
# The protocol documents F = 0~200 for G0; with F0 firmware 4.10.0 skips the move (mc_line: ``if(feed_rate!=0)``)
FEED_RANGE = Range(0.0, 200.0, lo_open=True)
FIRMWARE = Choice((ANY, *RELEASES))


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """The scene -> arm frame transform, the feed rate and the reach check's settings."""

    base_x: float = setting(-0.47, "x of the arm's base axis in the scene, m", SCENE_SPAN)
    base_y: float = setting(-0.09, "y of the arm's base axis in the scene, m", SCENE_SPAN)
    rotation: float = setting(0.0, "direction the arm faces (its +X), degrees counter-clockwise from the scene's +x", ANGLE)
    tool_offset: float = setting(0.0, "added to every Z, mm: the firmware's Z at which the gripper's fingertips touch the table", OFFSET_MM)
    feed_rate: float = setting(
        100.0, "speed of every move (G0 F): the rate of Grbl's planner in joint space, units per minute of 6400 "
        "motor steps (80° of joint rotation, firmware 4.3+), not mm/min (docs/robot.md)", FEED_RANGE,
    )
    max_segment: float = setting(
        20.0, "longest G0, mm: longer moves are split so the arm keeps to the simulator's straight line; 0: one G0 per move",
        Range(0.0, 1000.0),
    )
    grip_wait: float = setting(500.0, "pause after opening or closing the gripper (G2004 P), ms; 0 for none", Range(0.0, 10_000.0))
    effector_front: float = setting(56.65, "end-effector offset forward of the wrist, mm (firmware default for work mode 0)", Range(0.0, 200.0))
    effector_height: float = setting(74.55, "end-effector offset below the wrist, mm (firmware default for work mode 0)", Range(0.0, 200.0))
    angle_margin: float = setting(2.0, "how far inside every joint limit each target must stay, degrees", Range(0.0, 20.0))
    firmware: str = setting(
        ANY, 'the arm\'s firmware release, "4.1" to "4.10"; "any": a target must suit every 4.x release', FIRMWARE,
    )
    clearance: float = setting(
        3.0, "least gap between a carried object and the bin's walls, mm: every carried move is checked",
        Range(0.0, 50.0),
    )
    lift: bool = setting(
        True, "raise a carried move that misses the clearance by the smallest whole mm that meets it (within reach, "
        "the release still wholly over the bin's opening); false: refuse the program instead",
    )

    def __post_init__(self) -> None:
        validate_ranges(self, prefix="robot.")
        problem = feed_problem(self.feed_rate)
        if problem is not None:
            raise ValueError(f"robot.feed_rate = {problem}")

    def to_dict(self) -> dict[str, Any]:
        return to_mapping(self)




def feed_problem(value: float) -> str | None:
    """Why a feed rate in range cannot be sent, or None: checked on the ``F`` the G-code prints, since a
    rate that rounds to ``F0`` (two decimals) makes firmware 4.10 skip every move while answering ok."""
    if as_sent(value) > 0:
        return None
    return (
        f"{value:g} is written F{mm(value)} in the G-code (two decimals), and with F0 firmware 4.10 skips every "
        "move yet answers ok: use at least 0.01"
    )


def robot_from_mapping(data: Mapping[str, Any], where: str | None = None) -> RobotConfig:
    return build(RobotConfig, data, where, prefix="robot.")


def load_robot(path: str | Path | None) -> RobotConfig:
    """The ``[robot]`` table of a TOML config file (the defaults without a file or table).

    An unknown table or key is an error naming it, as for every other table."""
    if path is None:
        return RobotConfig()
    return robot_from_mapping(config_table(path, "robot"), str(path))


register_table("robot", RobotConfig)
