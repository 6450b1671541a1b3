"""Sending a program to a uArm Swift Pro over USB serial, one line at a time.

The protocol (the Swift Pro firmware 4.x source, ``src/uarm_protocol.c``, and
its protocol document): 115200 baud, 8N1; a command is one ASCII line; prefixed
``#N `` the firmware answers ``$N ok`` (a query's answer follows the ``ok``), or
``$N E2x`` when it refuses the command. Moves and gripper commands are answered
only once the arm has finished them (the firmware reports them when it is idle
again), so waiting for each ``ok`` before sending the next line keeps the arm
exactly one step behind the screen. ``P`` queries and ``S`` system commands are
answered at once, even while the arm moves. Lines starting ``@`` are the
firmware's unsolicited reports (power, limit switch, ...) and are skipped, but
for ``@5 V0``: the power supply is gone (``report_parse_result`` prints
``@5 V<status>`` whenever ``get_power_status`` changes), the motors are
unpowered, and sending stops with a one-line error.

Opening the port resets the arm's Arduino, which boots and prints its banner
(``src/uarm_swift.c``): ``device name``, ``soft ver``, ``api ver``,
``work mode`` and last ``@1``. :meth:`Link.startup` waits for that ``@1``.
"""

from __future__ import annotations

import dataclasses
import errno
import re
import time
from typing import Any, Callable, Sequence

from uarm_tui.errors import UarmError, install_hint

BAUD_RATES = (9600, 19200, 38400, 57600, 115200, 230400, 250000)  # --baud's choices; the Swift Pro's is 115200
INSTALL_HINT = f"pyserial is not installed: {install_hint('robot')}"
# E20-E23 and E26-E27 from add_result_to_report (src/uarm_protocol.c, V4.10.0); E24-E25 from the protocol
# document's "Err Output" table (doc/uArm Swift Pro Protocol V4.2.0_en.pdf)
ERROR_CODES = {
    "E20": "the firmware does not know this command",
    "E21": "a parameter is wrong",
    "E22": "the position is out of reach",
    "E23": "the command buffer is full",
    "E24": "the power supply is not connected",
    "E25": "the operation failed",
    "E26": "the encoder communication failed",
    "E27": "the motors are disabled (detached); attach them with M17",
}
QUERY = 0  # the line number of queries and of the stop command, outside the program's 1, 2, 3 ...
STOP_COMMAND = "S1000 V0"  # "suspend motion" (the protocol document; S1000 arrived in 4.5.0)
STOP_WAIT = 5.0  # seconds to wait for the stop command's ok (a second Ctrl-C gives up at once)
PAUSE = re.compile(r"G2004 P(\d+)")
POWER_LOST = re.compile(r"@5\s+V0")  # src/uarm_protocol.c: the power report, V0 = no power supply


class LinkError(UarmError):
    """The port or the arm misbehaved: one line, exit 2."""


def power_lost(doing: str, where: str) -> LinkError:
    return LinkError(
        f"the arm reports that its power supply was lost (@5 V0) {doing}: the motors are unpowered and the arm "
        "may sag; check its power cable and switch",
        where,
    )


def import_serial() -> Any:
    """pyserial, or a one-line error telling how to install it."""
    try:
        import serial  # noqa: PLC0415 - optional extra, imported only to send
    except ImportError:
        raise UarmError(INSTALL_HINT) from None
    return serial


def open_port(port: str, baud: int) -> Any:
    """An exclusively opened serial port; a missing, busy or unusable port is a one-line error."""
    serial = import_serial()
    try:
        return serial.Serial(port, baudrate=baud, timeout=0.05, write_timeout=2.0, exclusive=True)
    except serial.SerialException as exc:
        raise LinkError(f"cannot open the serial port: {_why(exc)}", port) from None
    except (OSError, ValueError) as exc:
        raise LinkError(f"cannot open the serial port: {_why(exc)}", port) from None


def _why(exc: BaseException) -> str:
    code = getattr(exc, "errno", None)
    text = str(exc)
    if code == errno.ENOENT or "No such file" in text:
        return "no such device (is the arm plugged in? see ls /dev/ttyACM* /dev/ttyUSB*)"
    if code in (errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK) or "lock" in text.lower() or "busy" in text.lower():
        return "the port is busy (another program, such as uArm Studio, has it open)"
    if code == errno.EACCES or "Permission denied" in text:
        return "permission denied (add yourself to the dialout group)"
    return " ".join(text.split()) or type(exc).__name__


@dataclasses.dataclass
class Progress:
    """How far sending got: the command reads it after Ctrl-C."""

    total: int
    acknowledged: int = 0  # lines answered ok, in order
    in_flight: int | None = None  # index (0-based) of the line sent and not yet answered


@dataclasses.dataclass(frozen=True)
class Banner:
    """What the arm said when it started: its firmware release and work mode."""

    version: str  # as printed, e.g. "V4.10.0"
    work_mode: int


class LineReader:
    """Whole reply lines from a port, each wait bounded by a deadline."""

    def __init__(self, port: Any) -> None:
        self.port = port
        self.buffer = b""

    def next_line(self, deadline: float) -> bytes | None:
        """The next line (without its end), or None if the deadline passes first."""
        while b"\n" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self.port.timeout = min(left, 0.05)
            chunk = self.port.read(self.port.in_waiting or 1)
            if chunk:
                self.buffer += chunk
                if len(self.buffer) > 4096 and b"\n" not in self.buffer:
                    return self._take(len(self.buffer))  # endless garbage: hand it over as one "line"
        line, _, self.buffer = self.buffer.partition(b"\n")
        return line.rstrip(b"\r")

    def _take(self, n: int) -> bytes:
        line, self.buffer = self.buffer[:n], self.buffer[n:]
        return line


def show_reply(raw: bytes) -> str:
    text = raw.decode("ascii", errors="replace")
    text = "".join(ch if ch.isprintable() else "?" for ch in text)
    return repr(text if len(text) <= 40 else text[:37] + "...")


def pause_after(command: str) -> float:
    """Seconds a ``G2004 P<ms>`` line holds back the next command (0 for any other line).

    The firmware answers G2004 at once and then parses no queued command until
    the pause is over (``parse_cmd_line`` waits for ``gcode_delay_flag``), so
    the *next* line's ok comes that much later."""
    m = PAUSE.fullmatch(command)
    return int(m.group(1)) / 1000.0 if m else 0.0


class Link:
    """One open port: the start-up banner, queries, the program, and the stop command."""

    def __init__(self, port: Any, where: str) -> None:
        self.port = port
        self.where = where
        self.reader = LineReader(port)
        self.serial = import_serial()

    def write(self, n: int, command: str) -> None:
        try:
            self.port.write(f"#{n} {command}\n".encode("ascii"))
            self.port.flush()
        except (self.serial.SerialException, OSError) as exc:
            raise LinkError(f"cannot write line {n} ({command}): {_why(exc)}", self.where) from None

    def reply(self, n: int, command: str, timeout: float, on_other: Callable[[int, str], bool] | None = None) -> str:
        """The text after ``$n ok`` (a query's answer; "" for a command), or a one-line LinkError.

        ``on_other(k, answer)`` may accept a reply for another line ``k`` (True: skip it)."""
        try:
            return wait_ok(self.reader, n, command, timeout, self.where, on_other)
        except (self.serial.SerialException, OSError) as exc:
            raise LinkError(f"lost the port while waiting for line {n} ({command}): {_why(exc)}", self.where) from None

    def query(self, command: str, timeout: float) -> str:
        self.write(QUERY, command)
        return self.reply(QUERY, command, timeout)

    def startup(self, timeout: float) -> Banner:
        """Wait for the banner's ``@1``; read ``soft ver`` and ``work mode`` from it (or ask, if it lacks them:
        4.1 prints only ``@1``)."""
        deadline = time.monotonic() + timeout
        seen: dict[str, str] = {}
        while True:
            try:
                raw = self.reader.next_line(deadline)
            except (self.serial.SerialException, OSError) as exc:
                raise LinkError(f"lost the port while waiting for the arm to start: {_why(exc)}", self.where) from None
            if raw is None:
                raise LinkError(
                    f"the arm did not start within {timeout:g} s (no '@1' after opening the port); is it switched "
                    "on, does it talk at this baud rate, and did its board restart (unplug and replug the USB cable)?",
                    self.where,
                )
            text = raw.decode("ascii", errors="replace").strip()
            if text == "@1":
                break
            key, colon, value = text.partition(":")
            if colon and key.strip() in ("soft ver", "work mode"):
                seen[key.strip()] = value.strip()
        version = seen.get("soft ver") or self.query("P2203", timeout).strip()
        mode = seen.get("work mode")
        if mode is None:
            mode = self.query("P2400", timeout).strip().lstrip("V")
        if not mode.isdigit():
            raise LinkError(f"the arm reported work mode {mode!r}, not a number", self.where)
        return Banner(version, int(mode))

    def pose(self, timeout: float) -> tuple[float, float, float]:
        """Where the effector is now (``P2220``: ``$0 ok X.. Y.. Z..``), mm in the arm's frame."""
        answer = self.query("P2220", timeout)
        m = re.fullmatch(r"\s*X(\S+)\s+Y(\S+)\s+Z(\S+)\s*", answer)
        try:
            point = tuple(float(v) for v in m.groups()) if m else ()
        except ValueError:
            point = ()
        if len(point) != 3 or not all(abs(v) < 1e4 for v in point):
            raise LinkError(f"unexpected answer to P2220 (where is the arm?): {show_reply(answer.encode())}", self.where)
        return point  # type: ignore[return-value]

    def send_program(
        self, commands: Sequence[str], *, timeout: float, progress: Progress, on_ok: Callable[[int], None] = lambda i: None,
    ) -> None:
        """Send ``commands`` one at a time as ``#N COMMAND``, each only after the previous one's ``ok``.

        A line after ``G2004 P<ms>`` gets ``timeout`` plus that pause."""
        for i, command in enumerate(commands):
            n = i + 1
            progress.in_flight = i
            self.write(n, command)
            self.reply(n, command, timeout + (pause_after(commands[i - 1]) if i else 0.0))
            progress.in_flight = None
            progress.acknowledged = n
            on_ok(i)

    def stop(self, progress: Progress, wait: float = STOP_WAIT) -> str:
        """Send the stop command (``S1000 V0``) after Ctrl-C or an error; wait up to ``wait`` s for its ok and
        say what became of it.

        The line in flight may still be acknowledged meanwhile: it then counts."""

        def late_ok(k: int, answer: str) -> bool:
            if progress.in_flight is not None and k == progress.in_flight + 1 and answer.lower() == "ok":
                progress.acknowledged, progress.in_flight = k, None
                return True
            return False

        try:
            self.write(QUERY, STOP_COMMAND)
        except UarmError as exc:
            return f"could not send the stop command ({STOP_COMMAND}): {exc.problem}: switch the arm off"
        try:
            self.reply(QUERY, STOP_COMMAND, wait, late_ok)
        except UarmError as exc:
            return f"sent the stop command ({STOP_COMMAND}) but {exc.problem}: switch the arm off"
        except KeyboardInterrupt:
            return f"sent the stop command ({STOP_COMMAND}), interrupted again before its reply"
        return f"the arm acknowledged the stop command ({STOP_COMMAND}) and holds where it is"


def wait_ok(
    reader: LineReader, n: int, command: str, timeout: float, where: str, on_other: Callable[[int, str], bool] | None = None,
) -> str:
    """Wait for ``$n ok`` and return what follows it; an error code, a foreign reply or silence is a
    one-line LinkError (``on_other(k, answer)`` may accept a reply for another line ``k``)."""
    deadline = time.monotonic() + timeout
    while True:
        raw = reader.next_line(deadline)
        if raw is None:
            raise LinkError(
                f"no reply to line {n} ({command}) within {timeout:g} s; is the arm switched on, "
                f"and does it talk at this baud rate?",
                where,
            )
        text = raw.decode("ascii", errors="replace").strip()
        if POWER_LOST.fullmatch(text):
            raise power_lost(f"while waiting for line {n} ({command})", where)
        if not text or text.startswith("@"):
            continue  # blank, or an unsolicited report
        words = text.split()
        if on_other is not None and len(words) > 1 and re.fullmatch(r"\$\d+", words[0]) and words[0] != f"${n}":
            if on_other(int(words[0][1:]), words[1]):
                continue
        if words[0] == f"${n}" and len(words) > 1:
            answer = words[1]
            if answer.lower() == "ok":
                return text.split(None, 2)[2] if len(words) > 2 else ""
            meaning = ERROR_CODES.get(answer.upper())
            detail = f"{answer} ({meaning})" if meaning else show_reply(raw)
            raise LinkError(f"the arm refused line {n} ({command}): {detail}", where)
        raise LinkError(
            f"unexpected reply to line {n} ({command}): {show_reply(raw)}; expected '${n} ok' (wrong baud rate?)",
            where,
        )
