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

Two tolerances stand for the firmware's arithmetic, which is 32-bit ``float``
on the AVR where ours is 64-bit (docs/robot.md, "The envelope"): every angle
stays at least ``FLOAT_TOLERANCE`` inside its limits even with no margin, and
neither arm may be within ``LEVEL_TOLERANCE`` of level (angle 0), where
``acos``'s argument is within a rounding of 1: the firmware's may round past 1,
give NaN and refuse the move (E22). The point checked is the one sent, its
coordinates rounded to the two decimals the G-code carries (:func:`sent_point`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from uarm_tui.robot.config import RobotConfig
from uarm_tui.robot.firmware import V4_8, ArmModel, models
from uarm_tui.robot.transform import ArmPoint
from uarm_tui.robot.written import as_sent

# The Swift Pro of firmware 4.2 and later (src/uarm_coord_convert.c); uarm_tui.robot.firmware has every release
LOWER_ARM = V4_8.lower_arm  # mm, ARM_A
UPPER_ARM = V4_8.upper_arm  # mm, ARM_B
SHOULDER_HEIGHT = V4_8.shoulder_height  # mm, Z_BASIC: the shoulder axis above the base frame's origin
SHOULDER_FORWARD = V4_8.shoulder_forward  # mm, length_center_to_origin: the shoulder axis ahead of the base axis


# Measured with tests/robot_firmware.py's float32 emulation over 60,000 targets across the joint range: its
# angles differ from ours by at most 0.002° (and its cosines by 5e-7) away from level; within 0.1° of level
# about 1 in 70 comes out NaN. Both tolerances keep a factor of 5 or more on that.
FLOAT_TOLERANCE = 0.01  # degrees: the least distance inside every limit, whatever the margin
LEVEL_TOLERANCE = 0.25  # degrees: the least |angle| of either arm (cos 0.25° = 1 - 9.5e-6)
_LEVEL_COS = math.cos(math.radians(LEVEL_TOLERANCE))


def sent_point(p: ArmPoint) -> ArmPoint:
    """``p`` as the G-code writes it (two decimals): the target the firmware is given."""
    return ArmPoint(as_sent(p.x), as_sent(p.y), as_sent(p.z))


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


def _cosines(p: ArmPoint, cfg: RobotConfig, arm: ArmModel) -> tuple[float, float, float, float, float] | None:
    """``coord_to_angle``'s two ``acos`` arguments (lower arm, upper arm), the wrist's height over the
    shoulder, and the wrist's x and y; None where the arms cannot form a triangle to the wrist."""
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
    return ca, cb, height, x, y


def joints(p: ArmPoint, cfg: RobotConfig, arm: ArmModel = V4_8) -> Joints | None:
    """The angles ``arm``'s firmware computes for an effector target (``coord_to_angle``), or None where it has none."""
    found = _cosines(p, cfg, arm)
    if found is None:
        return None
    ca, cb, height, x, y = found
    if not (-1.0 <= ca <= 1.0 and -1.0 <= cb <= 1.0):
        return None
    lower = math.degrees(math.acos(ca))
    upper = math.degrees(math.acos(cb))
    if height > arm.lower_arm * math.sin(math.radians(lower)):
        upper = -upper
    if arm.signed_lower and height < 0 and abs(height) > arm.upper_arm * math.sin(math.radians(upper)):
        lower = -lower  # the elbow is below the shoulder: the 4.8.0 rule
    return Joints(lower, upper, math.degrees(math.atan2(y, x)))


def level_arm(p: ArmPoint, cfg: RobotConfig, arm: ArmModel = V4_8) -> str | None:
    """Which arm (``"lower"``/``"upper"``) is within ``LEVEL_TOLERANCE`` of level at ``p``, if either."""
    found = _cosines(p, cfg, arm)
    if found is None:
        return None
    for name, cos in (("lower", found[0]), ("upper", found[1])):
        if abs(cos) >= _LEVEL_COS:
            return name
    return None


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


def margin_of(cfg: RobotConfig) -> float:
    """Degrees each angle must stay inside its limits: ``angle_margin``, and never less than ``FLOAT_TOLERANCE``."""
    return max(cfg.angle_margin, FLOAT_TOLERANCE)


def _problem(p: ArmPoint, cfg: RobotConfig, arm: ArmModel) -> str | None:
    level = level_arm(p, cfg, arm)
    if level is not None:
        return (
            f"{level}-arm angle within {LEVEL_TOLERANCE:g}° of level (0°), where the firmware's 32-bit arithmetic "
            "can round acos's argument past 1 and refuse the move (E22)"
        )
    j = joints(p, cfg, arm)
    if j is None:
        return "beyond the arms' length (no joint angles reach it)"
    m = margin_of(cfg)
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
    stands for (negative: outside; -inf: no solution, an arm level, or a solution somewhere else)."""
    if p.x <= 0:
        return -math.inf
    worst = math.inf
    for arm in models(cfg.firmware):
        j = joints(p, cfg, arm)
        if j is None or level_arm(p, cfg, arm) or math.dist(effector_point(j, cfg, arm), p) > ELSEWHERE_MM:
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
    """The first program line whose target, as sent (:func:`sent_point`), the arm cannot safely reach, and why
    (None: all fine)."""
    for line in lines:
        if line.arm is None:
            continue
        if line.scene is not None and line.scene[2] < 0:
            return line, "below the table (scene z < 0)"
        problem = reach_problem(sent_point(line.arm), cfg)
        if problem is not None:
            return line, problem
    return None
