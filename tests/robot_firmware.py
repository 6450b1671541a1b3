"""A fake uArm Swift Pro firmware on a pseudo-terminal, for the robot command's tests.

Written from the firmware's C source (SwiftProForArduino, github.com/uArm-Developer/SwiftProForArduino,
tags V4.1.0 to V4.10.0), never from uarm_tui's code, so the tests check uarm_tui
against something it did not write. Each behaviour names its file and tag:

- the banner printed at start-up (``src/uarm_swift.c``, ``uarm_swift_init``):
  V4.1.0 prints only ``@1``; V4.2.0 adds ``soft ver``, ``api ver`` and
  ``work mode`` lines before it; V4.4.0 adds ``device name`` first;
- the line protocol (``src/uarm_protocol.c``, ``receive_cmd_line`` and
  ``add_result_to_report``): ``#N`` lines, ``$N ok`` or ``$N E2x``; ``P`` and
  ``S`` commands answered at once (the "asyn" pack), ``G`` and ``M`` in order;
- ``G0`` (``src/motion_control.c``, ``mc_line``): E27 when the motors are
  detached (V4.10.0), E22 when ``coord_to_angle``'s angles fail
  ``is_angle_legal`` (``src/uarm_coord_convert.c``); in V4.10.0 F0 leaves the arm where it is;
- the kinematics per release (``src/uarm_coord_convert.c``; ``.h`` in V4.10.0):
  arm lengths, shoulder height, the -4° minimum and the lower-arm sign rule of
  V4.8.0; before V4.8.0 an elbow-below-shoulder target is solved with the elbow
  above, so the arm ends up elsewhere (``P2220`` then says where);
- ``G2004 P<ms>`` (``src/uarm_peripheral.c``, ``gcode_cmd_delay``, and
  ``parse_cmd_line``): answered at once, then no queued command is parsed until
  the pause is over;
- ``P2220`` (``uarm_cmd_p2220``): ``$N ok X.. Y.. Z..`` with four decimals
  (``dtostrf(x, 5, 4, ..)``); ``P2203``: the version; ``P2400``: ``V<work mode>``;
- ``S1000 V0`` / ``V1`` (suspend / resume motion) from V4.5.0 (its README:
  "Add S1000 start/stop motion interface"); E20 before.

The firmware computes in 32-bit floats (AVR: ``double`` is ``float``). Whether a
``G0`` is refused (E22) is decided by :class:`Kinematics32`, the same arithmetic
in numpy's float32, operation by operation in the C source's order, from the
``G0``'s text (``read_float`` of ``src/nuts_bolts.c``); :class:`Kinematics`, in
Python's floats, says where the arm goes. A test can make it answer something
else, or nothing, for any line.
"""

from __future__ import annotations

import fcntl
import math
import os
import re
import select
import struct
import termios
import threading
import time
import tty
from typing import Callable, Sequence

import numpy as np

NUMBER = r"-?\d+(?:\.\d+)?"
G0 = re.compile(rf"G0 X({NUMBER}) Y({NUMBER}) Z({NUMBER}) F({NUMBER})")
LINE = re.compile(r"#(\d+) (.*)")
MODEL = object()  # an answer function returns this for "as the firmware would answer"
FRONT, HEIGHT = 56.65, 74.55  # DEFAULT_NORMAL_FRONT / _HEIGHT, work mode 0 (src/uarm_common.h, every 4.x tag)
RAD_TO_DEG = 180.0 / math.pi
JOINT_SAMPLES = 16  # points of the trail per G0

# answer(n, command) -> bytes to write back, None to stay silent, or MODEL
Answer = Callable[[int, str], object]


def standard_answer(n: int, command: str) -> object:
    return MODEL


def version_of(text: str) -> tuple[int, ...]:
    return tuple(int(v) for v in text.lstrip("V").split("."))


class Kinematics:
    """``src/uarm_coord_convert.c`` of one release, Swift Pro branch (not UARM_MINI, not UARM_2500)."""

    def __init__(self, version: tuple[int, ...]) -> None:
        if version < (4, 2):  # V4.1.0
            self.arm_a, self.arm_b, self.z_basic, self.min_a, self.min_b = 142.0, 158.8, 106.1, 1.0, 1.0
        elif version < (4, 8):  # V4.2.0 .. V4.7.0
            self.arm_a, self.arm_b, self.z_basic, self.min_a, self.min_b = 142.07, 158.81, 107.4, 0.0, 0.0
        else:  # V4.8.0 .. V4.10.0: ARMA_MIN_ANGLE = ARMB_MIN_ANGLE = -4.0
            self.arm_a, self.arm_b, self.z_basic, self.min_a, self.min_b = 142.07, 158.81, 107.4, -4.0, -4.0
        self.sign_rule = version >= (4, 8)
        self.center = 13.2  # length_center_to_origin

    def is_angle_legal(self, a: float, b: float, c: float) -> bool:
        if any(math.isnan(v) for v in (a, b, c)):
            return False
        if a > 135.6 or a < self.min_a or b > 119.9 or b < self.min_b:
            return False
        if 180 - a - b > 151 or 180 - a - b < 10:
            return False
        return -90 <= c <= 90

    def coord_to_angle(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        stretch = math.sqrt(x * x + y * y) - self.center
        height = z - self.z_basic
        a2, b2 = self.arm_a ** 2, self.arm_b ** 2
        xx = stretch * stretch + height * height
        xxx = a2 - b2 + xx
        anglea = _acos_deg((stretch * xxx - height * _sqrt(4.0 * a2 * xx - xxx * xxx)) / (xx * 2.0 * self.arm_a) if xx else math.nan)
        xxx = b2 - a2 + xx
        angleb = _acos_deg((stretch * xxx + height * _sqrt(4.0 * b2 * xx - xxx * xxx)) / (xx * 2.0 * self.arm_b) if xx else math.nan)
        if height > self.arm_a * math.sin(anglea / RAD_TO_DEG):
            angleb = -angleb
        if self.sign_rule and abs(height) > self.arm_b * math.sin(angleb / RAD_TO_DEG) and height < 0.0:
            anglea = -anglea  # V4.8.0
        if x == 0:
            anglec = 90.0 if y > 0 else -90.0
        elif x < 0:
            anglec = math.nan
        else:
            anglec = math.atan(y / x) * RAD_TO_DEG
        return anglea, angleb, anglec

    def margin(self, x: float, y: float, z: float) -> float:
        """Degrees from ``G0`` (x, y, z)'s angles to the nearest bound of ``is_angle_legal`` (NaN: no angles)."""
        a, b, c = self.coord_to_angle(*effect2arm(x, y, z))
        bounds = ((a, self.min_a, 135.6), (b, self.min_b, 119.9), (180 - a - b, 10, 151), (c, -90, 90))
        return min(min(v - lo, hi - v) for v, lo, hi in bounds)

    def accepts(self, x: float, y: float, z: float) -> bool:
        """Whether ``G0`` to the effector target (x, y, z) passes (no E22)."""
        return self.is_angle_legal(*self.coord_to_angle(*effect2arm(x, y, z)))

    def lands(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """Where the effector ends up after an accepted ``G0`` to (x, y, z)."""
        return arm2effect(*self.angle_to_coord(*self.coord_to_angle(*effect2arm(x, y, z))))

    def angle_to_coord(self, a: float, b: float, c: float) -> tuple[float, float, float]:
        ra, rb, rc = a / RAD_TO_DEG, b / RAD_TO_DEG, c / RAD_TO_DEG
        stretch = math.cos(ra) * self.arm_a + math.cos(rb) * self.arm_b
        height = math.sin(ra) * self.arm_a - math.sin(rb) * self.arm_b
        return ((stretch + self.center) * math.cos(rc), (stretch + self.center) * math.sin(rc), height + self.z_basic)


F32 = np.float32
RAD_TO_DEG_32 = F32(57.29578)  # RAD_TO_DEG (src/uarm_coord_convert.h), a float on the AVR
MAX_INT_DIGITS = 8  # src/nuts_bolts.h


def read_float32(texts: Sequence[str]) -> np.ndarray:
    """``read_float`` (``src/nuts_bolts.c``) of each number: its digits as an integer, then scaled by
    float32 multiplications by 0.01 (and 0.1 or 10), as the firmware parses a G-code word."""
    ints, exps, negative = [], [], []
    for text in texts:
        sign = text[:1] in "+-"
        digits, exp, count, decimal = 0, 0, 0, False
        for ch in text[1:] if sign else text:
            if ch.isdigit():
                count += 1
                if count <= MAX_INT_DIGITS:
                    exp -= decimal
                    digits = digits * 10 + int(ch)
                elif not decimal:
                    exp += 1
            elif ch == "." and not decimal:
                decimal = True
            else:
                break
        ints.append(digits)
        exps.append(exp)
        negative.append(text.startswith("-"))
    value = np.array(ints, dtype=np.uint32).astype(F32)
    exp = np.array(exps)
    live = value != 0
    while np.any(live & (exp <= -2)):
        step = live & (exp <= -2)
        value = np.where(step, value * F32(0.01), value)
        exp = np.where(step, exp + 2, exp)
    value = np.where(live & (exp < 0), value * F32(0.1), value)
    while np.any(live & (exp > 0)):
        step = live & (exp > 0)
        value = np.where(step, value * F32(10.0), value)
        exp = np.where(step, exp - 1, exp)
    return np.where(np.array(negative), -value, value).astype(F32)


class Kinematics32:
    """``coord_effect2arm``, ``coord_to_angle`` and ``is_angle_legal`` in 32-bit floats, over arrays of targets.

    Each operation rounds to float32 as the AVR's does; the constants are floats
    (``ARM_A2`` is ``ARM_A*ARM_A`` folded in float). numpy's ``arccos`` stands in
    for avr-libc's ``acos``: both give NaN outside [-1, 1], which is what matters
    here (its last bit may differ)."""

    def __init__(self, version: tuple[int, ...]) -> None:
        k = Kinematics(version)
        self.arm_a, self.arm_b, self.z_basic = F32(k.arm_a), F32(k.arm_b), F32(k.z_basic)
        self.min_a, self.min_b, self.sign_rule = F32(k.min_a), F32(k.min_b), k.sign_rule

    def angles(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The firmware's (anglea, angleb, anglec) for effector targets (float32 arrays); NaN where it has none."""
        with np.errstate(all="ignore"):
            x, y, z = (np.asarray(v, dtype=F32) for v in (x, y, z))
            base = np.where(x > 0, np.arctan(y / x), np.where(x == 0, np.where(y > 0, F32(90), F32(-90)) / RAD_TO_DEG_32, F32(np.nan)))
            x = x - F32(FRONT) * np.cos(base)  # coord_effect2arm
            y = y - F32(FRONT) * np.sin(base)
            z = z + F32(HEIGHT)
            a, b = self.arm_a, self.arm_b
            a2, b2 = F32(a * a), F32(b * b)
            stretch = np.sqrt(x * x + y * y) - F32(13.2)
            height = z - self.z_basic
            xx = stretch * stretch + height * height
            xxx = (a2 - b2) + xx
            anglea = np.arccos((stretch * xxx - height * np.sqrt(F32(4.0) * a2 * xx - xxx * xxx)) / (xx * F32(2.0) * a)) * RAD_TO_DEG_32
            xxx = (b2 - a2) + xx
            angleb = np.arccos((stretch * xxx + height * np.sqrt(F32(4.0) * b2 * xx - xxx * xxx)) / (xx * F32(2.0) * b)) * RAD_TO_DEG_32
            angleb = np.where(height > a * np.sin(anglea / RAD_TO_DEG_32), -angleb, angleb)
            if self.sign_rule:  # V4.8.0
                anglea = np.where((np.abs(height) > b * np.sin(angleb / RAD_TO_DEG_32)) & (height < 0), -anglea, anglea)
            anglec = np.where(x == 0, np.where(y > 0, F32(90), F32(-90)), np.where(x < 0, F32(np.nan), np.arctan(y / x) * RAD_TO_DEG_32))
        return anglea.astype(F32), angleb.astype(F32), anglec.astype(F32)

    def legal(self, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        """``is_angle_legal``, element by element (NaN is illegal: every comparison with it is false)."""
        between = (F32(180) - a) - b
        return (
            (a <= F32(135.6)) & (a >= self.min_a) & (b <= F32(119.9)) & (b >= self.min_b)
            & (between <= F32(151)) & (between >= F32(10)) & (c <= F32(90)) & (c >= F32(-90))
        )

    def accepts(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Whether ``G0`` to each target (already float32, as parsed) passes ``mc_line``'s check (no E22)."""
        return self.legal(*self.angles(x, y, z))

    def accepts_text(self, xs: Sequence[str], ys: Sequence[str], zs: Sequence[str]) -> np.ndarray:
        """As :meth:`accepts`, for the numbers as the G-code writes them."""
        return self.accepts(read_float32(xs), read_float32(ys), read_float32(zs))


def _sqrt(v: float) -> float:
    return math.sqrt(v) if v >= 0 else math.nan  # C's sqrt of a negative number is NaN


def _acos_deg(v: float) -> float:
    return math.acos(v) * RAD_TO_DEG if -1.0 <= v <= 1.0 else math.nan  # C's acos outside [-1, 1] is NaN


def _base(x: float, y: float) -> float:
    if x == 0:
        return (90 if y > 0 else -90) / RAD_TO_DEG
    return math.nan if x < 0 else math.atan(y / x)


def effect2arm(x: float, y: float, z: float) -> tuple[float, float, float]:
    """``coord_effect2arm``: the wrist of an effector target."""
    c = _base(x, y)
    return x - FRONT * math.cos(c), y - FRONT * math.sin(c), z + HEIGHT


def arm2effect(x: float, y: float, z: float) -> tuple[float, float, float]:
    """``coord_arm2effect``: the effector of a wrist position."""
    c = _base(x, y)
    return x + FRONT * math.cos(c), y + FRONT * math.sin(c), z - HEIGHT


class FakeFirmware:
    """Use as a context manager; ``path`` is the serial device to give ``--port``."""

    def __init__(
        self,
        answer: Answer = standard_answer,
        on_line: Callable[[int, str], None] | None = None,
        *,
        version: str = "V4.10.0",
        work_mode: int = 0,
        banner: bool = True,
        pose: tuple[float, float, float] = (170.0, -10.0, 140.0),
        motors_attached: bool = True,
    ) -> None:
        self.answer = answer
        self.on_line = on_line
        self.version = version
        self.kin = Kinematics(version_of(version))
        self.kin32 = Kinematics32(version_of(version))
        self.work_mode = work_mode
        self.banner = banner
        self.pose = pose  # the effector, as P2220 reports it
        self.motors_attached = motors_attached
        self.suspended = False  # after S1000 V0
        self.gripping = False  # after M2232 V1 (close, per the protocol document), until M2232 V0
        # where the effector goes: (gripping, point) sampled along each G0, which mc_line runs as one straight
        # line in joint space (the three angles turned together), so the points are the arm's, not the program's
        self.trail: list[tuple[bool, tuple[float, float, float]]] = []
        self.received: list[str] = []  # the commands, in order, without "#N "
        self.ids: list[int] = []
        self.malformed: list[bytes] = []  # lines that were not "#N COMMAND"
        self.replies: list[tuple[float, bytes]] = []  # what was written back, with when
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # as pyserial sets it: no echo, no line editing, from the first byte
        # packet mode: the master learns when the other side flushes its input, which pyserial does as it opens
        # the port; the fake boots then, as the real board restarts when the port opens (DTR)
        fcntl.ioctl(self._master, termios.TIOCPKT, struct.pack("i", 1))
        self.path = os.ttyname(self._slave)
        self._wake_r, self._wake_w = os.pipe()
        self._stop = threading.Event()
        self._arrived = threading.Condition()
        self._busy_until = 0.0  # a G2004 pause holds queued commands back until then (monotonic)
        self._due: list[tuple[float, bytes]] = []  # replies to write at a time
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> "FakeFirmware":
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        os.write(self._wake_w, b"x")  # wake the select at once
        self._thread.join(30)
        assert not self._thread.is_alive(), "the fake firmware's thread did not stop"
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):  # closed only once the thread is gone
            os.close(fd)

    def wait_received(self, count: int, timeout: float = 10.0) -> bool:
        """Block until ``count`` lines have arrived (True), or ``timeout`` passes (False)."""
        with self._arrived:
            return self._arrived.wait_for(lambda: len(self.ids) >= count, timeout)

    def _banner_text(self) -> bytes:
        v = version_of(self.version)
        lines = []
        if v >= (4, 4):
            lines.append("device name : SwiftPro\r\n")
        if v >= (4, 2):
            lines += [f"soft ver : {self.version}\r\n", "api ver : V4.0.5\r\n", f"work mode : {self.work_mode}\r\n"]
        return ("".join(lines) + "@1\n").encode()

    def _run(self) -> None:
        buffer = b""
        while not self._stop.is_set():
            now = time.monotonic()
            for due in [d for d in self._due if d[0] <= now]:
                self._due.remove(due)
                self._write(due[1])
            wait = min([0.02] + [d[0] - now for d in self._due])
            ready, _, _ = select.select([self._master, self._wake_r], [], [], max(wait, 0.0))
            if self._master not in ready:
                continue
            try:
                packet = os.read(self._master, 4096)
            except OSError:  # the other side closed; the slave fd we hold keeps it usable
                continue
            if packet[:1] != b"\0":  # a control packet: the port was opened (its input flushed)
                if self.banner:
                    self._write(self._banner_text())
                continue
            buffer += packet[1:]
            while b"\n" in buffer:
                raw, _, buffer = buffer.partition(b"\n")
                self._line(raw.rstrip(b"\r"))

    def _write(self, data: bytes) -> None:
        self.replies.append((time.monotonic(), data))
        os.write(self._master, data)

    def _line(self, raw: bytes) -> None:
        m = LINE.fullmatch(raw.decode("ascii", errors="replace"))
        if m is None:
            self.malformed.append(raw)
            return
        n, command = int(m.group(1)), m.group(2)
        with self._arrived:
            self.ids.append(n)
            self.received.append(command)
            self._arrived.notify_all()
        if self.on_line is not None:
            self.on_line(n, command)
        reply = self.answer(n, command)
        if reply is MODEL:
            self._respond(n, command)
        elif reply:
            self._write(reply)  # type: ignore[arg-type]

    def _respond(self, n: int, command: str) -> None:
        """What the firmware says: queries and system commands at once, G and M after any pause."""
        if command[:1] in "PS":
            self._write(f"${n} {self._execute(command)}\n".encode())
            return
        when = max(time.monotonic(), self._busy_until)
        result = self._execute(command)
        if command.startswith("G2004 P"):
            self._busy_until = when + int(command[7:]) / 1000.0
        self._due.append((when, f"@5 V1\r\n${n} {result}\n".encode()))  # a power report now and then, then the answer

    def _angles(self, point: tuple[float, float, float]) -> tuple[float, float, float]:
        """The joint angles of an accepted target, in Python's floats (for the trail and the pose); an arm
        within a rounding of level (Python's cosine just past 1, float32's not) counts as level."""
        return tuple(0.0 if math.isnan(v) else v for v in self.kin.coord_to_angle(*effect2arm(*point)))  # type: ignore[return-value]

    def _execute(self, command: str) -> str:
        v = version_of(self.version)
        if command == "P2220":
            x, y, z = self.pose
            return f"ok X{x:.4f} Y{y:.4f} Z{z:.4f}"
        if command == "P2203":
            return f"ok {self.version}"
        if command == "P2400":
            return f"ok V{self.work_mode}"
        if command in ("S1000 V0", "S1000 V1") and v >= (4, 5):
            self.suspended = command.endswith("V0")
            return "ok"
        if re.fullmatch(r"M2232 V[01]", command):
            self.gripping = command.endswith("V1")
            return "ok"
        if re.fullmatch(r"G2004 P\d+", command):
            return "ok"
        m = G0.fullmatch(command)
        if m is None:
            return "E20"
        if not self.motors_attached and v >= (4, 10):
            return "E27"
        x, y, z, f = (float(g) for g in m.groups())
        if not self.kin32.accepts_text(*([g] for g in m.groups()[:3]))[0]:  # the AVR's float arithmetic decides
            return "E22"
        angles = self._angles((x, y, z))
        if f != 0 or v < (4, 10):  # mc_line of V4.10.0: with F0 nothing moves
            here = self._angles(self.pose)
            for i in range(1, JOINT_SAMPLES + 1):
                a = [u + (w - u) * i / JOINT_SAMPLES for u, w in zip(here, angles)]
                self.trail.append((self.gripping, arm2effect(*self.kin.angle_to_coord(*a))))
            self.pose = arm2effect(*self.kin.angle_to_coord(*angles))
        return "ok"
