"""What each Swift Pro firmware release (4.1 to 4.10) does differently, from its source.

Read from SwiftProForArduino (github.com/uArm-Developer/SwiftProForArduino),
``src/uarm_coord_convert.c`` (``src/uarm_coord_convert.h`` in 4.10.0), the
Swift Pro branch (neither ``UARM_MINI`` nor ``UARM_2500``), at each tag:

- V4.1.0: arms 142.0 / 158.8 mm, shoulder 106.1 mm up, both arm angles >= 1°.
- V4.2.0 to V4.7.0: arms 142.07 / 158.81 mm, shoulder 107.4 mm up, both >= 0°.
- V4.8.0 to V4.10.0: as 4.2, but both arm angles >= -4°, and ``coord_to_angle``
  negates the lower-arm angle when the elbow drops below the shoulder (the
  ``fabs(_height) > ARM_B*sin(angleb) && _height < 0`` rule). Before 4.8.0 the
  firmware keeps ``acos``'s positive angle there, so it drives the elbow *above*
  the shoulder, to another point than the one asked for.

Everywhere: lower arm <= 135.6°, upper arm <= 119.9°, 10° <= 180 - lower - upper
<= 151°, base within ±90°, the shoulder axis 13.2 mm ahead of the base axis.
The stop command (``S1000 V0``, "suspend motion") exists from V4.5.0 on
(README.md of V4.5.0: "Add S1000 start/stop motion interface").
"""

from __future__ import annotations

import dataclasses
import functools
import re

ANY = "any"
RELEASES = ("4.1", "4.2", "4.3", "4.4", "4.5", "4.6", "4.7", "4.8", "4.9", "4.10")


@dataclasses.dataclass(frozen=True)
class ArmModel:
    """One release family's geometry and joint limits (mm and degrees)."""

    name: str
    lower_arm: float  # ARM_A
    upper_arm: float  # ARM_B
    shoulder_height: float  # Z_BASIC
    lower_min: float  # ARMA_MIN_ANGLE
    upper_min: float  # ARMB_MIN_ANGLE
    signed_lower: bool  # the 4.8.0 sign rule for the lower-arm angle
    shoulder_forward: float = 13.2  # length_center_to_origin
    lower_max: float = 135.6  # ARMA_MAX_ANGLE
    upper_max: float = 119.9  # ARMB_MAX_ANGLE
    between: tuple[float, float] = (10.0, 151.0)  # ARMA_ARMB_MIN/MAX_ANGLE
    base: tuple[float, float] = (-90.0, 90.0)  # BASE_MIN/MAX_ANGLE


V4_1 = ArmModel("4.1", 142.0, 158.8, 106.1, 1.0, 1.0, False)
V4_2 = ArmModel("4.2-4.7", 142.07, 158.81, 107.4, 0.0, 0.0, False)
V4_8 = ArmModel("4.8-4.10", 142.07, 158.81, 107.4, -4.0, -4.0, True)


def version_tuple(text: str) -> tuple[int, ...] | None:
    """``"V4.10.0"`` or ``"4.10"`` -> ``(4, 10, 0)`` / ``(4, 10)``; None if it is no version."""
    m = re.fullmatch(r"[Vv]?(\d+(?:\.\d+)*)", text.strip())
    return tuple(int(p) for p in m.group(1).split(".")) if m else None


def model_of(release: str) -> ArmModel:
    """The arm model of a release ("4.1" ... "4.10", or a full version such as "V4.5.1")."""
    v = version_tuple(release)
    if v is None or v[:1] != (4,) or len(v) < 2 or not 1 <= v[1] <= 10:
        raise ValueError(f"unknown Swift Pro firmware {release!r} (known: 4.1 to 4.10)")
    return V4_1 if v[1] == 1 else (V4_2 if v[1] < 8 else V4_8)


@functools.lru_cache(maxsize=32)  # asked for every target of every program: the setting's few values, parsed once
def models(setting: str) -> tuple[ArmModel, ...]:
    """The models a ``[robot] firmware`` setting must satisfy: all of them for ``"any"``, newest first."""
    return (V4_8, V4_2, V4_1) if setting == ANY else (model_of(setting),)


def has_stop_command(version: tuple[int, ...]) -> bool:
    return version >= (4, 5)
