"""The Swift Pro's reach: the firmware's own inverse kinematics and joint limits.

A point is reachable exactly when the Swift Pro firmware (Grbl-based 4.x,
``src/uarm_coord_convert.c``) accepts it *and* drives the arm to it: it removes
the end-effector offsets, solves the two arm angles and the base angle, and
refuses the move (``E22``) when an angle leaves its range. We run the same
arithmetic here, before anything is sent, with a margin inside every limit,
for the firmware release ``[robot] firmware`` names (every 4.x release for
``"any"``; :mod:`uarm_tui.robot.firmware`). The angles are the arm's true,
signed angles: where the elbow is below the shoulder the lower-arm angle is
negative, as 4.8.0 and later compute it (earlier releases keep the positive
angle and move elsewhere, so a negative angle is refused for them). The limits
are linear in the angles, so the set of legal joint angles is convex: a ``G0``
move, which the firmware runs as one straight line in joint space between two
legal targets, never leaves it on the way.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from uarm_tui.robot.config import RobotConfig
from uarm_tui.robot.firmware import V4_8, ArmModel, models
from uarm_tui.robot.transform import ArmPoint

# The Swift Pro of firmware 4.2 and later (src/uarm_coord_convert.c); uarm_tui.robot.firmware has every release
LOWER_ARM = V4_8.lower_arm  # mm, ARM_A
UPPER_ARM = V4_8.upper_arm  # mm, ARM_B
SHOULDER_HEIGHT = V4_8.shoulder_height  # mm, Z_BASIC: the shoulder axis above the base frame's origin
SHOULDER_FORWARD = V4_8.shoulder_forward  # mm, length_center_to_origin: the shoulder axis ahead of the base axis


class Joints(NamedTuple):
    """The firmware's three angles, degrees: lower arm, upper arm, base."""

    lower: float
    upper: float
    base: float


def wrist_point(p: ArmPoint, cfg: RobotConfig) -> tuple[float, float, float] | None:
    """The effector target moved back to the wrist (``coord_effect2arm``); None behind the base."""
    if p.x < 0 or (p.x == 0 and p.y == 0):
        return None
    base = math.atan2(p.y, p.x)
    return (p.x - cfg.effector_front * math.cos(base), p.y - cfg.effector_front * math.sin(base), p.z + cfg.effector_height)


def joints(p: ArmPoint, cfg: RobotConfig, arm: ArmModel = V4_8) -> Joints | None:
    """The angles ``arm``'s firmware computes for an effector target (``coord_to_angle``), or None where it has none."""
    w = wrist_point(p, cfg)
    if w is None:
        return None
    x, y, z = w
    stretch = math.hypot(x, y) - arm.shoulder_forward
    height = z - arm.shoulder_height
    xx = stretch * stretch + height * height
    if xx == 0:
        return None
    a2, b2 = arm.lower_arm * arm.lower_arm, arm.upper_arm * arm.upper_arm
    ka = a2 - b2 + xx
    kb = b2 - a2 + xx
    ra, rb = 4.0 * a2 * xx - ka * ka, 4.0 * b2 * xx - kb * kb
    if ra < 0 or rb < 0:  # farther than both arms stretched out, or closer than they fold
        return None
    ca = (stretch * ka - height * math.sqrt(ra)) / (xx * 2.0 * arm.lower_arm)
    cb = (stretch * kb + height * math.sqrt(rb)) / (xx * 2.0 * arm.upper_arm)
    if not (-1.0 <= ca <= 1.0 and -1.0 <= cb <= 1.0):
        return None
    lower = math.degrees(math.acos(ca))
    upper = math.degrees(math.acos(cb))
    if height > arm.lower_arm * math.sin(math.radians(lower)):
        upper = -upper
    if arm.signed_lower and height < 0 and abs(height) > arm.upper_arm * math.sin(math.radians(upper)):
        lower = -lower  # the elbow is below the shoulder: the 4.8.0 rule
    return Joints(lower, upper, math.degrees(math.atan2(y, x)))


def effector_point(j: Joints, cfg: RobotConfig, arm: ArmModel = V4_8) -> ArmPoint:
    """Forward kinematics (``angle_to_coord`` then ``coord_arm2effect``): where angles put the effector."""
    la, ub, bc = (math.radians(v) for v in j)
    stretch = math.cos(la) * arm.lower_arm + math.cos(ub) * arm.upper_arm + arm.shoulder_forward
    z = math.sin(la) * arm.lower_arm - math.sin(ub) * arm.upper_arm + arm.shoulder_height
    x, y = stretch * math.cos(bc), stretch * math.sin(bc)
    return ArmPoint(x + cfg.effector_front * math.cos(bc), y + cfg.effector_front * math.sin(bc), z - cfg.effector_height)


ELSEWHERE_MM = 0.01  # farther than this from the target, the firmware's angles put the arm somewhere else


def limits(arm: ArmModel) -> tuple[tuple[str, tuple[float, float]], ...]:
    """``is_angle_legal``'s four ranges, by name."""
    return (
        ("lower-arm angle", (arm.lower_min, arm.lower_max)),
        ("upper-arm angle", (arm.upper_min, arm.upper_max)),
        ("angle between the arms", arm.between),
        ("base angle", arm.base),
    )


def _values(j: Joints) -> tuple[float, float, float, float]:
    return (j.lower, j.upper, 180.0 - j.lower - j.upper, j.base)


def _problem(p: ArmPoint, cfg: RobotConfig, arm: ArmModel) -> str | None:
    j = joints(p, cfg, arm)
    if j is None:
        return "beyond the arms' length (no joint angles reach it)"
    m = cfg.angle_margin
    for (name, (lo, hi)), value in zip(limits(arm), _values(j)):
        if not lo + m <= value <= hi - m:
            return f"{name} {value:.1f}° outside [{lo + m:g}°, {hi - m:g}°]"
    there = effector_point(j, cfg, arm)
    if math.dist(there, p) > ELSEWHERE_MM:  # before 4.8.0: the elbow below the shoulder, solved above it
        return (
            f"lower-arm angle below 0° (elbow below the shoulder): the firmware would move the arm to "
            f"({there.x:.1f}, {there.y:.1f}, {there.z:.1f}) instead"
        )
    return None


def reach_problem(p: ArmPoint, cfg: RobotConfig) -> str | None:
    """Why the Swift Pro cannot reach ``p`` with ``cfg.angle_margin`` to spare, or None if it can.

    Checked for every firmware release ``cfg.firmware`` stands for; the answer names the release."""
    if p.x <= 0:
        return "behind or beside the base (the arm reaches only where X > 0)"
    for arm in models(cfg.firmware):
        problem = _problem(p, cfg, arm)
        if problem is not None:
            return f"{problem} (firmware {arm.name})"
    return None


def slack(p: ArmPoint, cfg: RobotConfig) -> float:
    """Degrees between ``p``'s joint angles and the nearest joint limit, over the releases ``cfg.firmware``
    stands for (negative: outside; -inf: no solution, or a solution somewhere else)."""
    if p.x <= 0:
        return -math.inf
    worst = math.inf
    for arm in models(cfg.firmware):
        j = joints(p, cfg, arm)
        if j is None or math.dist(effector_point(j, cfg, arm), p) > ELSEWHERE_MM:
            return -math.inf
        worst = min(worst, *(min(v - lo, hi - v) for (_, (lo, hi)), v in zip(limits(arm), _values(j))))
    return worst


def joint_path_deviation(a: ArmPoint, b: ArmPoint, cfg: RobotConfig, samples: int = 32) -> float:
    """How far (mm) a G0 move from ``a`` to ``b`` strays from the straight line between them.

    The firmware interpolates the three joint angles linearly, so the effector
    follows a curve; the simulator moved in a straight line."""
    arm = models(cfg.firmware)[0]
    ja, jb = joints(a, cfg, arm), joints(b, cfg, arm)
    if ja is None or jb is None:
        return math.inf
    worst = 0.0
    for k in range(1, samples):
        t = k / samples
        p = effector_point(Joints(*(u + (v - u) * t for u, v in zip(ja, jb))), cfg, arm)
        worst = max(worst, _distance_to_segment(p, a, b))
    return worst


def _distance_to_segment(p: ArmPoint, a: ArmPoint, b: ArmPoint) -> float:
    ab = [v - u for u, v in zip(a, b)]
    ap = [v - u for u, v in zip(a, p)]
    length2 = sum(c * c for c in ab)
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, sum(x * y for x, y in zip(ap, ab)) / length2))
    return math.dist(p, [u + c * t for u, c in zip(a, ab)])


def first_unreachable(lines: Any, cfg: RobotConfig) -> tuple[Any, str] | None:
    """The first program line whose target the arm cannot safely reach, and why (None: all fine)."""
    for line in lines:
        if line.arm is None:
            continue
        if line.scene is not None and line.scene[2] < 0:
            return line, "below the table (scene z < 0)"
        problem = reach_problem(line.arm, cfg)
        if problem is not None:
            return line, problem
    return None
