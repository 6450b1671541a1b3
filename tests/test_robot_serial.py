"""``uarm-tui robot --port``: the program sent to a fake Swift Pro firmware on a pseudo-terminal.

Each test runs the real command line (``uarm_tui.cli.main``) against
:class:`robot_firmware.FakeFirmware`, a model of the Swift Pro firmware written
from its C source, which records every line it receives and answers as the
firmware would, or with an error, garbage or nothing, as the test asks. The
shipped replay carries the object level with the bin's rim, which by default is
lifted 3 mm; most tests run it with ``[robot] clearance = 0``, the recorded
program, and one runs the lifted program as a user gets it.
"""

from __future__ import annotations

import math
import re
import signal
import sys
from pathlib import Path
from typing import Callable

import pytest

from cli_helpers import cli
from robot_firmware import MODEL, FakeFirmware
from uarm_tui.robot import serial_link

serial = pytest.importorskip("serial")

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = str(ROOT / "replays" / "default-test.jsonl")


@pytest.fixture(scope="module")
def zero(tmp_path_factory) -> Path:
    """A config that lets the shipped episode's carry pass level with the bin's rim."""
    path = tmp_path_factory.mktemp("robot") / "zero.toml"
    path.write_text("[robot]\nclearance = 0\n")
    return path


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> Path:
    """As ``zero``, without the gripper's pauses (the fake firmware really waits them out)."""
    path = tmp_path_factory.mktemp("robot") / "quick.toml"
    path.write_text("[robot]\nclearance = 0\ngrip_wait = 0\n")
    return path


def config(tmp_path: Path, text: str) -> str:
    path = tmp_path / "robot.toml"
    path.write_text("[robot]\nclearance = 0\n" + text)
    return str(path)


def program_lines(*args: str) -> list[str]:
    """The commands ``--gcode`` prints, without its comment line at the top (which is not sent)."""
    rc, out, err = cli("robot", *args, "--gcode")
    assert rc == 0, err
    assert out.startswith("; uarm-tui: the first G0 goes to the start pose in one unsplit move")
    return [line for line in out.splitlines() if not line.startswith(";")]


def send(fw: FakeFirmware, cfg: Path | str, *more: str) -> tuple[int, str, str]:
    return cli("robot", SHIPPED, "--config", str(cfg), "--port", fw.path, "--startup-wait", "5", *more)


def one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("uarm-tui: error: ")
    return lines[0]


def test_the_shipped_replay_arrives_complete_and_in_order(zero):
    expected = program_lines(SHIPPED, "--config", str(zero))
    with FakeFirmware() as fw:  # the arm already at the start pose: the approach is the start pose's line
        rc, out, err = send(fw, zero, "--timeout", "2")
    assert rc == 0, err
    assert fw.received == ["P2220", *expected]  # where is the arm? then every line, in order, nothing else
    assert fw.ids == [0, *range(1, len(expected) + 1)]  # numbered #1, #2, ... so each ok is matched
    assert fw.malformed == []
    # one progress line per acknowledged line, then the summary
    acks = [line for line in out.splitlines() if " ok  " in line]
    assert len(acks) == len(expected)
    assert acks[0].startswith(f" 1/{len(expected)} ok  {expected[0]}")
    assert out.rstrip().endswith(f"done: all {len(expected)} lines acknowledged")
    assert err == ""


def _ring_distance(u: float, v: float) -> float:
    """mm from a point (in the bin's frame, mm) to the shipped bin's walls, seen from above: the ring between
    its inner (20 mm) and outer (25 mm) half-size (the replay's bin: half_width 0.025, wall 0.005)."""
    au, av = abs(u), abs(v)
    if au < 20 and av < 20:
        return min(20 - au, 20 - av)
    return math.hypot(max(au - 25, 0.0), max(av - 25, 0.0))


def test_the_lifted_shipped_program_runs_on_the_fake_arm_and_clears_the_wall(tmp_path):
    """The default settings lift the shipped carry 3 mm: the fake firmware takes every line, and along the
    path its joints really take (sampled on each G0's joint-space line), the held cylinder (radius 7 mm, base
    20 mm below the tip) stays 3 mm clear of the bin's walls (top at 80 mm; the bin at X240 Y0 in the arm's frame)."""
    cfg = tmp_path / "lifted.toml"
    cfg.write_text("[robot]\ngrip_wait = 0\n")  # the default clearance and lift; no pauses
    expected = program_lines(SHIPPED, "--config", str(cfg))
    assert "G0 X170 Y10 Z103 F100" in expected  # lifted
    with FakeFirmware() as fw:
        rc, out, err = send(fw, cfg, "--timeout", "2")
    assert rc == 0, err
    assert fw.received == ["P2220", *expected] and fw.malformed == []
    assert out.startswith("step 4: lifted 3.0 mm to clear the bin wall by 3 mm")
    assert out.rstrip().endswith(f"done: all {len(expected)} lines acknowledged")
    carried = [p for gripping, p in fw.trail if gripping]
    near = [(z - 20.0 - 80.0, (x, y, z)) for x, y, z in carried if _ring_distance(x - 240.0, y) < 7.0 + 3.0]
    assert near, "the carry passes over the wall"
    assert min(near)[0] >= 3.0 - 1e-6, min(near)
    # and the arm released the cylinder where the simulator did, 3 mm higher: (-0.24, -0.10, 0.103) in the scene
    assert carried[-1] == pytest.approx((230.0, -10.0, 103.0), abs=1e-6)


def test_an_error_reply_stops_sending_with_one_line(zero):
    def refuse_third(n: int, command: str) -> object:
        return b"$3 E22\n" if n == 3 else MODEL

    expected = program_lines(SHIPPED, "--config", str(zero))
    with FakeFirmware(refuse_third) as fw:
        rc, out, err = send(fw, zero, "--timeout", "2")
    assert rc == 2
    line = one_error_line(err)
    assert f"the arm refused line 3 ({expected[2]}): E22 (the position is out of reach)" in line
    assert "2 of" in line and "lines were acknowledged" in line
    assert line.endswith("; the arm acknowledged the stop command (S1000 V0) and holds where it is")
    assert fw.received == ["P2220", *expected[:3], "S1000 V0"]  # nothing after the refused line but the stop command
    assert fw.suspended


@pytest.mark.parametrize(
    "code, meaning",
    [
        ("E24", "the power supply is not connected"),
        ("E25", "the operation failed"),
        ("E26", "the encoder communication failed"),
        ("E27", "the motors are disabled (detached); attach them with M17"),
    ],
)
def test_the_protocol_s_error_codes_are_printed_with_their_meaning(zero, code, meaning):
    with FakeFirmware(lambda n, c: f"${n} {code}\n".encode() if n == 3 else MODEL) as fw:
        rc, out, err = send(fw, zero, "--timeout", "2")
    assert rc == 2
    assert f"the arm refused line 3 (G0 X170 Y-10 Z140 F100): {code} ({meaning})" in one_error_line(err)


def test_detached_motors_are_refused_by_the_firmware_model_with_e27(quick):
    with FakeFirmware(motors_attached=False) as fw:  # mc_line returns UARM_ENABLE_ERROR (V4.10.0)
        rc, out, err = send(fw, quick, "--timeout", "2")
    assert rc == 2 and "E27 (the motors are disabled" in one_error_line(err)


def test_silence_is_a_timeout_with_one_line(zero):
    def silent_second(n: int, command: str) -> object:
        return None if n == 2 else MODEL

    expected = program_lines(SHIPPED, "--config", str(zero))
    with FakeFirmware(silent_second) as fw:
        rc, out, err = send(fw, zero, "--timeout", "0.3")
    assert rc == 2
    line = one_error_line(err)
    assert f"no reply to line 2 ({expected[1]}) within 0.3 s" in line
    assert "1 of" in line
    assert line.endswith("; the arm acknowledged the stop command (S1000 V0) and holds where it is")
    assert fw.received == ["P2220", *expected[:2], "S1000 V0"]  # line 2 may still be running: stopped
    assert fw.suspended


def test_a_line_finishing_while_the_stop_command_is_answered_after_a_timeout_counts(quick):
    """Line 2's ok comes late, just before the stop command's: the message counts it."""
    def late(n: int, command: str) -> object:
        if n == 2:
            return None
        return b"$2 ok\n$0 ok\n" if command == "S1000 V0" else MODEL

    expected = program_lines(SHIPPED, "--config", str(quick))
    with FakeFirmware(late) as fw:
        rc, out, err = send(fw, quick, "--timeout", "0.3")
    assert rc == 2
    line = one_error_line(err)
    assert f"no reply to line 2 ({expected[1]}) within 0.3 s" in line
    assert f"; 2 of {len(expected)} lines were acknowledged; the arm acknowledged the stop command" in line


def power_lost_at(line: int) -> Callable[[int, str], object]:
    """The fake reports its power supply gone (``@5 V0``) instead of answering ``line``, and then answers it
    nothing (its motors are unpowered)."""
    return lambda n, c: b"@5 V0\r\n" if n == line else MODEL


def test_a_power_loss_report_stops_sending_with_one_line(quick):
    """``@5 V0`` was skipped like any report, and the sender waited out --timeout for an ok that never came."""
    expected = program_lines(SHIPPED, "--config", str(quick))
    with FakeFirmware(power_lost_at(3)) as fw:
        rc, out, err = send(fw, quick, "--timeout", "5")
    assert rc == 2
    line = one_error_line(err)
    assert f"the arm reports that its power supply was lost (@5 V0) while waiting for line 3 ({expected[2]})" in line
    assert f"; 2 of {len(expected)} lines were acknowledged; " in line
    assert line.endswith("the arm acknowledged the stop command (S1000 V0) and holds where it is")
    assert fw.received == ["P2220", *expected[:3], "S1000 V0"]
    assert fw.suspended


@pytest.mark.parametrize("answer", [power_lost_at(3), lambda n, c: None if n == 3 else MODEL], ids=["power", "silence"])
def test_after_an_error_firmware_without_a_stop_command_says_to_switch_off(quick, answer):
    with FakeFirmware(answer, version="V4.4.0") as fw:
        rc, out, err = send(fw, quick, "--timeout", "0.5")
    assert rc == 2
    assert one_error_line(err).endswith(
        "this firmware has no stop command (S1000 came with 4.5.0): switch the arm off to stop it at once")
    assert "S1000 V0" not in fw.received


def test_a_silent_stop_command_is_waited_for_at_most_timeout(quick):
    """The arm answers nothing after line 2: the stop command goes out, and its silence is reported."""
    with FakeFirmware(lambda n, c: MODEL if n == 0 and c == "P2220" or 0 < n < 2 else None) as fw:
        rc, out, err = send(fw, quick, "--timeout", "0.3")
    assert rc == 2
    line = one_error_line(err)
    assert "no reply to line 2" in line
    assert "sent the stop command (S1000 V0) but no reply to line 0 (S1000 V0) within 0.3 s" in line
    assert fw.received[-1] == "S1000 V0"


def test_a_pause_gives_the_next_line_more_time(tmp_path):
    """G2004 is answered at once; the firmware then holds the next command until the pause is over."""
    cfg = config(tmp_path, "grip_wait = 800\n")
    with FakeFirmware() as fw:
        # 0.8 s pause > 0.5 s timeout: allowed for (no park: its first line would wait out the last pause too)
        rc, out, err = send(fw, cfg, "--timeout", "0.5", "--no-park")
    assert rc == 0, err
    # the line after the first pause was answered more than --timeout after it was sent: the model paused
    pause = fw.received.index("G2004 P800")  # its line number (P2220 is #0)
    paused_at = [t for t, data in fw.replies if f"${pause} ok".encode() in data][0]
    answered_at = [t for t, data in fw.replies if f"${pause + 1} ok".encode() in data][0]
    assert answered_at - paused_at >= 0.8


def test_garbage_as_from_a_wrong_baud_rate_is_one_line(zero):
    with FakeFirmware(lambda n, c: b"\xf8\x80\x1c~\xfe\r\n") as fw:
        rc, out, err = send(fw, zero, "--timeout", "0.5")
    assert rc == 2
    line = one_error_line(err)
    assert "unexpected reply to line 0 (P2220)" in line and "wrong baud rate" in line
    assert len(fw.received) == 1


def test_a_reply_for_another_line_is_refused(zero):
    with FakeFirmware(lambda n, c: f"${n + 1} ok\n".encode()) as fw:
        rc, out, err = send(fw, zero, "--timeout", "0.5")
    assert rc == 2
    assert "expected '$0 ok'" in one_error_line(err)
    assert len(fw.received) == 1


def interrupt_while_waiting_for(monkeypatch, fw: FakeFirmware, line: int) -> None:
    """A real SIGINT in the main thread, raised once the fake has line ``line`` and the sender waits for its ok.

    Deterministic: the signal is raised by the thread that handles it, at a known
    point (``signal.raise_signal`` runs the handler before it returns), never by
    another thread at a random moment."""
    original = serial_link.wait_ok

    def waiting(reader, n, command, *rest, **kw):
        if n == line:
            assert fw.wait_received(line + 1)  # P2220 (#0), then lines 1 .. line
            signal.raise_signal(signal.SIGINT)
        return original(reader, n, command, *rest, **kw)

    monkeypatch.setattr(serial_link, "wait_ok", waiting)


def test_ctrl_c_stops_at_once_and_names_the_last_acknowledged_step(quick, monkeypatch):
    expected = program_lines(SHIPPED, "--config", str(quick))
    with FakeFirmware(lambda n, c: None if n == 4 else MODEL) as fw:  # line 4 keeps running
        interrupt_while_waiting_for(monkeypatch, fw, 4)
        rc, out, err = send(fw, quick, "--timeout", "5")
    assert rc == 130
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "the arm acknowledged the stop command (S1000 V0) and holds where it is" in lines[0]
    assert f"the last acknowledged was line 3/{len(expected)} ({expected[2]};" in lines[0]
    assert f"line 4 ({expected[3]}) had been sent" in lines[0]
    assert fw.received == ["P2220", *expected[:4], "S1000 V0"]  # the stop command, and nothing else after line 4
    assert fw.suspended


def test_a_line_finishing_while_the_stop_command_is_answered_counts(quick, monkeypatch):
    """Line 4's ok arrives just before the stop command's: it was acknowledged, and the report says so."""
    expected = program_lines(SHIPPED, "--config", str(quick))

    def late(n: int, command: str) -> object:
        if n == 4:
            return None
        return b"$4 ok\n$0 ok\n" if command == "S1000 V0" else MODEL

    with FakeFirmware(late) as fw:
        interrupt_while_waiting_for(monkeypatch, fw, 4)
        rc, out, err = send(fw, quick, "--timeout", "5")
    assert rc == 130
    line = one_line(err)
    assert f"the last acknowledged was line 4/{len(expected)} ({expected[3]};" in line and "had been sent" not in line


def test_ctrl_c_on_firmware_without_a_stop_command_says_so(quick, monkeypatch):
    with FakeFirmware(lambda n, c: None if n == 4 else MODEL, version="V4.4.0") as fw:
        interrupt_while_waiting_for(monkeypatch, fw, 4)
        rc, out, err = send(fw, quick, "--timeout", "5")
    assert rc == 130
    assert "this firmware has no stop command (S1000 came with 4.5.0)" in one_line(err)
    assert "S1000 V0" not in fw.received


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


# --- start-up -------------------------------------------------------------------------
def test_no_banner_is_a_timeout_with_one_line(zero):
    with FakeFirmware(banner=False) as fw:
        rc, out, err = cli("robot", SHIPPED, "--config", str(zero), "--port", fw.path, "--startup-wait", "0.3")
    assert rc == 2
    assert "the arm did not start within 0.3 s (no '@1' after opening the port)" in one_error_line(err)
    assert fw.received == []


def test_an_arm_in_another_work_mode_is_refused_before_it_moves(zero):
    with FakeFirmware(work_mode=3) as fw:
        rc, out, err = send(fw, zero)
    assert rc == 2
    line = one_error_line(err)
    assert "the arm is in work mode 3, but the program assumes work mode 0" in line and "M2400 S0" in line
    assert fw.received == []


def test_firmware_4_1_prints_only_at_1_so_its_version_and_mode_are_asked(quick):
    expected = program_lines(SHIPPED, "--config", str(quick))
    with FakeFirmware(version="V4.1.1") as fw:
        rc, out, err = send(fw, quick, "--timeout", "2")
    assert rc == 0, err
    assert fw.received == ["P2203", "P2400", "P2220", *expected]
    assert "firmware V4.1.1, work mode 0" in out


def test_an_arm_with_other_firmware_than_configured_is_refused(tmp_path):
    cfg = config(tmp_path, 'firmware = "4.10"\n')
    with FakeFirmware(version="V4.5.0") as fw:
        rc, out, err = send(fw, cfg)
    assert rc == 2
    assert 'the arm runs firmware V4.5.0, but the reach check assumed [robot] firmware = "4.10"' in one_error_line(err)
    assert fw.received == []
    with FakeFirmware(version="V3.2.0") as fw:
        rc, out, err = send(fw, cfg)
    assert rc == 2 and "uarm-tui knows the Swift Pro firmware 4.1 to 4.10 only" in one_error_line(err)


# --- the first move -------------------------------------------------------------------
def test_the_first_move_rises_straight_up_then_crosses_above_the_scene(zero):
    """From wherever the arm is (P2220), never one G0 through the scene."""
    expected = program_lines(SHIPPED, "--config", str(zero))
    with FakeFirmware(pose=(230.0, 40.0, 10.0)) as fw:  # low, beside the bin
        rc, out, err = send(fw, zero, "--timeout", "2")
    assert rc == 0, err
    moves = [tuple(float(v) for v in re.findall(r"[XYZ](-?[\d.]+)", c)) for c in fw.received if c.startswith("G0")]
    approach = moves[: moves.index((170.0, -10.0, 140.0)) + 1]
    lift = [m for m in approach if m[:2] == (230.0, 40.0)]
    assert [m[2] for m in lift] == sorted(m[2] for m in lift) and lift[-1][2] == 140.0  # straight up to Z=140
    assert all(m[2] == 140.0 for m in approach[len(lift):])  # then across at that height to the start pose
    assert len(approach) > len(lift) > 1
    here = (230.0, 40.0, 10.0)
    for m in approach:  # every piece at most max_segment (20 mm)
        assert math.dist(here, m) <= 20.0 + 1e-6
        here = m
    assert fw.received[fw.received.index("G2004 P500") + 1 + len(approach):] == expected[3:]  # then the program


def test_the_arm_ends_parked_at_the_start_pose_with_its_gripper_open(quick):
    """The fake arm's own pose after the run: back at the start pose (170, -10, 140), not over the bin; after the
    release it never dips below the release's height (the fake samples each G0 along its joints' path)."""
    with FakeFirmware() as fw:
        rc, out, err = send(fw, quick, "--timeout", "2", "--feed", "20")
    assert rc == 0, err
    assert fw.pose == pytest.approx((170.0, -10.0, 140.0), abs=1e-6) and not fw.gripping
    assert {c.rsplit(" ", 1)[1] for c in fw.received if c.startswith("G0 ")} == {"F20"}  # --feed
    released = max(i for i, (gripping, _) in enumerate(fw.trail) if gripping)
    assert min(p[2] for _, p in fw.trail[released:]) >= 100.0 - 0.5  # G0's joint-space curve strays < 0.5 mm
    with FakeFirmware() as fw:
        rc, out, err = send(fw, quick, "--timeout", "2", "--no-park")
    assert rc == 0, err
    assert fw.pose == pytest.approx((230.0, -10.0, 100.0), abs=1e-6)  # left where the episode released the object


def test_an_approach_out_of_reach_is_refused_before_the_arm_moves(zero):
    with FakeFirmware(pose=(40.0, 0.0, 10.0)) as fw:  # folded in close to the base
        rc, out, err = send(fw, zero, "--timeout", "2")
    assert rc == 2
    line = one_error_line(err)
    assert "refused, nothing moved: the arm is at X=40 Y=0 Z=10 (P2220), and the approach from there fails" in line
    assert fw.received == ["P2220"]


def test_a_missing_port_is_one_line(tmp_path, zero):
    rc, out, err = cli("robot", SHIPPED, "--config", str(zero), "--port", str(tmp_path / "ttyACM9"))
    assert rc == 2
    assert "cannot open the serial port: no such device" in one_error_line(err)


def test_a_busy_port_is_one_line(zero):
    with FakeFirmware() as fw:
        holder = serial.Serial(fw.path, exclusive=True)  # another program has the arm
        try:
            rc, out, err = cli("robot", SHIPPED, "--config", str(zero), "--port", fw.path)
        finally:
            holder.close()
        assert rc == 2
        assert "the port is busy" in one_error_line(err)
        assert fw.received == []


def test_without_pyserial_sending_says_how_to_install_it(monkeypatch, zero):
    monkeypatch.setitem(sys.modules, "serial", None)  # import serial now raises ImportError
    rc, out, err = cli("robot", SHIPPED, "--config", str(zero), "--port", "/dev/ttyACM0")
    assert rc == 2
    assert err == "uarm-tui: error: pyserial is not installed: pip install 'uarm-tui[robot]' (in a checkout: pip install '.[robot]')\n"
    rc, out, err = cli("robot", SHIPPED, "--gcode", "--config", str(zero))  # printing the program needs no pyserial
    assert rc == 0 and [line for line in out.splitlines() if not line.startswith(";")][0] == "M2232 V0"


def test_a_feed_rate_that_prints_f0_is_refused_before_the_port_is_opened(tmp_path):
    """``feed_rate = 0.004`` was in (0, 200] but printed F0: firmware 4.10 skipped every move, the run reported
    success and the gripper closed at the rest pose. Now it is one line and the arm hears nothing."""
    cfg = config(tmp_path, "grip_wait = 0\nfeed_rate = 0.004\n")
    with FakeFirmware() as fw:
        rc, out, err = send(fw, cfg, "--timeout", "2")
    assert rc == 2, (out, err)
    assert "robot.feed_rate = 0.004 is written F0 in the G-code" in one_error_line(err)
    assert fw.received == [] and fw.trail == []


def test_out_of_reach_is_refused_before_the_port_is_opened(tmp_path, monkeypatch):
    config = tmp_path / "far.toml"
    config.write_text("[robot]\nbase_x = -0.9\n")  # the arm 0.6 m from the object: out of reach

    def no_opening(*args, **kwargs):
        raise AssertionError("the port was opened")

    with FakeFirmware() as fw:
        monkeypatch.setattr(serial, "Serial", no_opening)
        rc, out, err = cli("robot", SHIPPED, "--config", str(config), "--port", fw.path)
    assert rc == 2
    line = one_error_line(err)
    assert "refused, nothing sent: step 0 (start pose) goes to X=600.0 Y=-10.0 Z=140.0 mm" in line
    assert "out of the Swift Pro's reach" in line
    assert fw.received == []
