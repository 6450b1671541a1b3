"""Scene (metres) -> the arm's base frame (millimetres): a shift, a turn about z, a tool offset.

The arm stands on the scene's floor at (``base_x``, ``base_y``) facing
``rotation`` degrees from the scene's +x; its +X is forward, +Y to its left,
+Z up. The firmware positions a point of its end-effector; ``tool_offset``
shifts Z so that the gripper's fingertips, which is what the simulator's
gripper position is, land at the scene's height.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

from uarm_tui.robot.config import RobotConfig


class ArmPoint(NamedTuple):
    """A G0 target in the arm's base frame, mm."""

    x: float
    y: float
    z: float


def to_arm(point: Sequence[float], cfg: RobotConfig) -> ArmPoint:
    """Where a scene point (m) is in the arm's base frame (mm)."""
    dx, dy = point[0] - cfg.base_x, point[1] - cfg.base_y
    turn = math.radians(cfg.rotation)
    c, s = math.cos(turn), math.sin(turn)
    return ArmPoint((c * dx + s * dy) * 1000.0, (-s * dx + c * dy) * 1000.0, point[2] * 1000.0 + cfg.tool_offset)


def to_scene(p: ArmPoint, cfg: RobotConfig) -> tuple[float, float, float]:
    """The inverse of :func:`to_arm` (for drawings and tests)."""
    turn = math.radians(cfg.rotation)
    c, s = math.cos(turn), math.sin(turn)
    ax, ay = p.x / 1000.0, p.y / 1000.0
    return (cfg.base_x + c * ax - s * ay, cfg.base_y + s * ax + c * ay, (p.z - cfg.tool_offset) / 1000.0)


def scene_xy(x_mm: float, y_mm: float, cfg: RobotConfig) -> tuple[float, float]:
    """Where a point measured on the table in the arm's base frame (mm) is in the scene (m), seen from
    above: the inverse of :func:`to_arm`'s x and y (``robot --object X,Y``, ``--bin X,Y``)."""
    turn = math.radians(cfg.rotation)
    c, s = math.cos(turn), math.sin(turn)
    ax, ay = x_mm / 1000.0, y_mm / 1000.0
    return (cfg.base_x + c * ax - s * ay, cfg.base_y + s * ax + c * ay)
