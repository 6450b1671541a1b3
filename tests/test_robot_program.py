"""``uarm-tui robot`` without an arm: the frame, the reach check, the program, the [robot] table.

Expected numbers are worked out by hand from the definitions (the frame's
shift and turn, the arms' lengths), never taken from the code under test.
"""

from __future__ import annotations

import json
import math
import random
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import cli
from robot_firmware import G0, Kinematics, Kinematics32, arm2effect, effect2arm, read_float32
from uarm_tui.robot.clearance import first_shortfall
from uarm_tui.robot.config import RobotConfig, load_robot
from uarm_tui.robot.firmware import V4_8
from uarm_tui.robot.gcode import ProgramLine, approach, build_program, mm, move_line
from uarm_tui.robot.lift import CannotLift, plan_lifts
from uarm_tui.robot.reach import (
    FLOAT_TOLERANCE, LEVEL_TOLERANCE, LOWER_ARM, SHOULDER_FORWARD, SHOULDER_HEIGHT, UPPER_ARM, Joints, effector_point,
    first_unreachable, joints, limits, reach_problem, slack,
)
from uarm_tui.robot.transform import ArmPoint, to_arm, to_scene
from uarm_tui.errors import UarmError

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "replays" / "default-test.jsonl"
NUMBER = r"-?\d+(?:\.\d+)?"
RELEASES = {"4.1": (4, 1, 1), "4.7": (4, 7, 0), "4.10": (4, 10, 0)}  # one of each family (uarm_tui.robot.firmware)


@pytest.fixture(scope="module")
def zero(tmp_path_factory) -> str:
    """A config that lets the shipped episode's carry pass level with the bin's rim."""
    path = tmp_path_factory.mktemp("robot") / "zero.toml"
    path.write_text("[robot]\nclearance = 0\n")
    return str(path)


def shipped_steps() -> tuple[list[float], list[dict]]:
    """The start pose and the step lines of the shipped replay, read as plain JSON."""
    lines = SHIPPED.read_text().splitlines()
    return json.loads(lines[0])["scene"]["start"], [json.loads(line) for line in lines[1:]]


class Rec:
    def __init__(self, label: str, gripper, holding: bool = False) -> None:
        self.label, self.gripper, self.holding = label, gripper, holding


def commands(gcode: str) -> list[str]:
    """The commands ``--gcode`` printed, after its comment lines at the top (which the firmware ignores)."""
    lines = gcode.splitlines()
    start = next(i for i, line in enumerate(lines) if not line.startswith(";"))
    rest = lines[start:]
    assert start > 0 and lines[0].startswith("; ") and not any(line.startswith(";") for line in rest), gcode
    return rest


# --- the frame ----------------------------------------------------------------------
def test_the_frame_shifts_turns_and_scales_to_millimetres():
    cfg = RobotConfig(base_x=0.1, base_y=-0.2, rotation=90.0, tool_offset=12.0)
    # facing the scene's +y: a point 0.2 m further along +y is 200 mm straight ahead;
    # one 0.05 m along the scene's -x is on the arm's right (its +Y is the scene's -x)
    p = to_arm((0.05, 0.0, 0.03), cfg)
    assert p == pytest.approx((200.0, 50.0, 42.0))
    assert to_scene(p, cfg) == pytest.approx((0.05, 0.0, 0.03))


def test_the_default_frame_puts_the_active_space_in_front_of_the_arm():
    cfg = RobotConfig()
    corners = [(x, y, z) for x in (-0.32, -0.20) for y in (-0.12, -0.06) for z in (0.0, 0.14)]
    arm = [to_arm(c, cfg) for c in corners]
    assert min(p.x for p in arm) == pytest.approx(150.0) and max(p.x for p in arm) == pytest.approx(270.0)
    assert min(p.y for p in arm) == pytest.approx(-30.0) and max(p.y for p in arm) == pytest.approx(30.0)
    # every lattice point of the active space is reachable with the margin to spare
    points = [(-0.32 + 0.02 * i, -0.12 + 0.02 * j, 0.02 * k) for i in range(7) for j in range(4) for k in range(8)]
    assert all(reach_problem(to_arm(p, cfg), cfg) is None for p in points)


# --- the reach ----------------------------------------------------------------------
def test_reach_refuses_points_behind_the_base_and_beyond_the_arms():
    cfg = RobotConfig()
    assert "X > 0" in reach_problem(ArmPoint(-50.0, 100.0, 50.0), cfg)
    # at the shoulder's height the wrist reaches at most both arms stretched out ahead of the shoulder axis
    longest = SHOULDER_FORWARD + LOWER_ARM + UPPER_ARM + cfg.effector_front
    z = SHOULDER_HEIGHT - cfg.effector_height
    assert joints(ArmPoint(longest + 1.0, 0.0, z), cfg) is None
    assert "arms' length" in reach_problem(ArmPoint(longest + 1.0, 0.0, z), cfg)
    assert reach_problem(ArmPoint(200.0, 0.0, 100.0), cfg) is None


def test_forward_and_inverse_kinematics_agree_over_the_whole_joint_range():
    """Lower-arm angles from -4° (4.8.0's minimum, the elbow below the shoulder) to 135.6°."""
    cfg = RobotConfig(firmware="4.10")
    rng = random.Random(7)
    checked = 0
    while checked < 600:
        j = Joints(rng.uniform(-4, 135.6), rng.uniform(-4, 119.9), rng.uniform(-89, 89))
        if not 10 < 180 - j.lower - j.upper < 151:
            continue
        checked += 1
        assert joints(effector_point(j, cfg), cfg) == pytest.approx(j, abs=1e-6)


def test_the_margin_is_measured_inside_every_joint_limit():
    cfg = RobotConfig(angle_margin=0.0, firmware="4.10")
    # the lower arm 1 degree above its limit (the elbow below the shoulder), the rest comfortable
    near = effector_point(Joints(V4_8.lower_min + 1.0, 40.0, 0.0), cfg)
    assert slack(near, cfg) == pytest.approx(1.0)
    assert reach_problem(near, cfg) is None
    assert "lower-arm angle -3.0°" in reach_problem(near, RobotConfig(angle_margin=2.0, firmware="4.10"))


def test_legal_joint_angles_form_a_convex_set_so_g0_moves_stay_legal():
    """G0 interpolates the joints linearly; between two legal targets every pose is legal."""
    cfg = RobotConfig(angle_margin=0.0, firmware="4.10")
    rng = random.Random(3)

    def legal(j: Joints) -> bool:
        values = (j.lower, j.upper, 180 - j.lower - j.upper, j.base)
        return all(lo <= v <= hi for (_, (lo, hi)), v in zip(limits(V4_8), values))

    pairs = 0
    while pairs < 100:
        a = ArmPoint(rng.uniform(60, 340), rng.uniform(-200, 200), rng.uniform(-80, 220))
        b = ArmPoint(rng.uniform(60, 340), rng.uniform(-200, 200), rng.uniform(-80, 220))
        if reach_problem(a, cfg) or reach_problem(b, cfg):
            continue
        pairs += 1
        ja, jb = joints(a, cfg), joints(b, cfg)
        for t in (0.1, 0.25, 0.5, 0.75, 0.9):
            assert legal(Joints(*(u + (v - u) * t for u, v in zip(ja, jb))))


# --- the program --------------------------------------------------------------------
def test_the_shipped_replay_becomes_the_expected_program():
    start, steps = shipped_steps()
    cfg = RobotConfig(max_segment=0.0, grip_wait=0.0)  # one G0 per move, no pauses: one line per action
    program = build_program([Rec(s["label"], s["gripper"]) for s in steps], start, cfg)

    def g0(p):  # by hand: the default base is at (-0.47, -0.09), facing the scene's +x
        return f"G0 X{mm((p[0] + 0.47) * 1000)} Y{mm((p[1] + 0.09) * 1000)} Z{mm(p[2] * 1000)} F100"

    expected = ["M2232 V0", g0(start)]
    for s in steps:
        expected.append({"engage": "M2232 V1", "disengage": "M2232 V0"}.get(s["label"]) or g0(s["gripper"]))
    assert [line.text for line in program.lines] == expected
    assert expected[1] == "G0 X170 Y-10 Z140 F100"  # the start (-0.30, -0.10, 0.14), worked out by hand
    assert [line.step for line in program.lines] == [0, 0, *range(1, len(steps) + 1)]  # the start, then a line per step


def test_long_moves_are_split_into_short_straight_pieces():
    cfg = RobotConfig()  # max_segment 20 mm
    recs = [Rec("move", (-0.30, -0.10, 0.02)), Rec("engage", None), Rec("move", (-0.24, -0.08, 0.10))]
    program = build_program(recs, (-0.30, -0.10, 0.14), cfg)
    moves = program.moves()
    ends = [m.arm for m in moves]
    assert all(math.dist(a, b) <= cfg.max_segment + 1e-9 for a, b in zip(ends, ends[1:]))
    assert [m.arm for m in moves if m.step == 1][-1] == pytest.approx((170.0, -10.0, 20.0))
    assert len([m for m in moves if m.step == 1]) == 6  # 120 mm straight down in 20 mm pieces
    # the pieces lie on the straight line from (170, -10, 20) to (230, 10, 100)
    for m in (m for m in moves if m.step == 3):
        t = (m.arm.x - 170.0) / 60.0
        assert m.arm == pytest.approx((170.0 + 60 * t, -10.0 + 20 * t, 20.0 + 80 * t))
    assert [line.text for line in program.lines if line.arm is None] == ["M2232 V0", "G2004 P500", "M2232 V1", "G2004 P500"]


def test_coordinates_are_written_for_the_firmware():
    assert [mm(v) for v in (170.0, -10.0, 12.345, 0.001, -0.001, 99.999)] == ["170", "-10", "12.35", "0", "0", "100"]


# --- the [robot] table --------------------------------------------------------------
def test_a_robot_table_changes_the_frame(tmp_path):
    config = tmp_path / "robot.toml"
    config.write_text("[scene]\n\n[robot]\nbase_x = -0.26\nbase_y = -0.29\nrotation = 90\nfeed_rate = 60\nclearance = 0\n")
    rc, out, err = cli("robot", str(SHIPPED), "--config", str(config), "--gcode")
    assert rc == 0, err
    # facing the scene's +y from (-0.26, -0.29): the start (-0.30, -0.10, 0.14) is 190 mm ahead, 40 mm to the left
    assert commands(out)[2] == "G0 X190 Y40 Z140 F60"


@pytest.mark.parametrize(
    "text, message",
    [
        ("[robot]\nfeed = 100\n", "unknown key robot.feed (known keys:"),
        ("[robot]\nfeed_rate = 0\n", "robot.feed_rate must be in (0, 200], got 0"),
        ("[robot]\nfeed_rate = 1500\n", "robot.feed_rate must be in (0, 200], got 1500"),
        ("[robot]\nfeed_rate = 0.004\n", "robot.feed_rate = 0.004 is written F0 in the G-code (two decimals), and with "
         "F0 firmware 4.10 skips every move yet answers ok: use at least 0.01"),
        ("[robot]\nfirmware = 4.8\n", "robot.firmware must be \"any\", \"4.1\", "),
        ("[robot]\nfirmware = \"4.11\"\n", "robot.firmware must be \"any\", \"4.1\", "),
        ("[robot]\nclearance = -1\n", "robot.clearance must be in [0, 50], got -1"),
        ("[robot]\nrotation = 'left'\n", "robot.rotation must be a number in [-180, 180], got 'left'"),
        ("[robot]\nangle_margin = nan\n", "robot.angle_margin must be a finite number"),
        ("[robots]\n", "unknown table [robots] (known tables: [scene], [learn], [robot])"),
        ("robot = 3\n", "[robot] must be a table"),
    ],
)
def test_a_bad_robot_table_is_one_line_naming_the_key(tmp_path, text, message):
    config = tmp_path / "bad.toml"
    config.write_text(text)
    with pytest.raises(UarmError) as caught:
        load_robot(config)
    assert message in str(caught.value)
    rc, out, err = cli("robot", str(SHIPPED), "--config", str(config), "--gcode")
    assert rc == 2 and out == ""
    assert err == f"uarm-tui: error: {config}: {caught.value.problem}\n"


# --- the command --------------------------------------------------------------------
def test_the_listing_sends_nothing_and_shows_every_line(zero):
    rc, out, err = cli("robot", str(SHIPPED), "--config", zero)
    assert rc == 0, err
    program = commands(cli("robot", str(SHIPPED), "--gcode", "--config", zero)[1])
    for command in program:
        assert command in out
    assert "inside the Swift Pro's joint limits" in out
    assert out.rstrip().endswith("nothing sent: --gcode prints only the program, --port DEVICE sends it")


def test_the_default_table_runs_the_same_episode_as_the_shipped_replay(zero):
    """The shipped replay is the shipped table's greedy episode, so both give one program."""
    assert cli("robot", "--gcode", "--config", zero) == cli("robot", str(SHIPPED), "--gcode", "--config", zero)
    assert cli("robot", "--gcode", "--config", zero)[1].count("\n") > 5


def test_a_replay_and_a_table_together_are_refused():
    rc, out, err = cli("robot", str(SHIPPED), "--table", "t.npz")
    assert rc == 2 and err == "uarm-tui: error: give either a REPLAY file or --table, not both\n"


def test_bad_flags_are_refused_with_their_range():
    rc, out, err = cli("robot", str(SHIPPED), "--timeout", "0")
    assert rc == 2 and "argument --timeout: must be in (0, 600], got 0" in err
    rc, out, err = cli("robot", str(SHIPPED), "--baud", "12345")
    assert rc == 2 and "argument --baud: invalid choice: 12345" in err
    rc, out, err = cli("robot", str(SHIPPED), "--gcode", "--port", "/dev/ttyACM0")
    assert rc == 2 and "not allowed with argument" in err


def test_a_broken_replay_is_one_line(tmp_path):
    broken = tmp_path / "cut.jsonl"
    broken.write_bytes(SHIPPED.read_bytes()[:-20])
    rc, out, err = cli("robot", str(broken), "--gcode")
    assert rc == 2 and out == "" and err.startswith(f"uarm-tui: error: {broken}: line ")


def test_the_robot_package_imports_nothing_heavy():
    """Printing a program needs neither pyserial, nor numpy, nor the simulator, the learner or the dashboard."""
    code = (
        "import sys, uarm_tui.robot.config, uarm_tui.robot.transform, uarm_tui.robot.reach, uarm_tui.robot.gcode, "
        "uarm_tui.robot.serial_link\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} | {'.'.join(m.split('.')[:2]) for m in sys.modules}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True).stdout
    loaded = set(eval(out))
    assert "uarm_tui.robot" in loaded
    assert loaded.isdisjoint({"serial", "numpy", "textual", "pymunk", "gymnasium", "uarm_tui.sim", "uarm_tui.learn", "uarm_tui.ui"})


def test_a_failed_random_episode_is_listed_with_a_note(tmp_path, zero):
    replay = tmp_path / "random.jsonl"
    rc, out, err = cli("test", "--epsilon", "1", "--seed", "1", "--record", str(replay), "--quiet")
    assert rc == 0 and "failure" in out, (out, err)
    rc, out, err = cli("robot", str(replay), "--config", zero)
    assert rc == 0, err
    assert "note: this episode did not succeed in the simulator" in out
    steps = [json.loads(line) for line in replay.read_text().splitlines()[1:]]
    program = cli("robot", str(replay), "--gcode", "--config", zero)[1].splitlines()
    assert program.count("M2232 V1") == sum(s["label"] == "engage" for s in steps)


# --- the reach check against the firmware's own arithmetic (tests/robot_firmware.py) ----------
def grid_points() -> list[ArmPoint]:
    """A dense grid over the whole joint range (through the firmware's forward kinematics), elbow below
    the shoulder included, and a Cartesian grid around the arm with Z far below the base (negative Z)."""
    fk = Kinematics((4, 10, 0))
    points = []
    for i in range(-30, 71):  # lower arm -51° .. 119° in 1.7° steps, off the limits' round numbers
        for k in range(-36, 126, 3):  # upper arm -36° .. 123°
            for base in (-75.3, 40.7):
                points.append(ArmPoint(*arm2effect(*fk.angle_to_coord(i * 1.7 + 0.013, k + 0.027, base))))
    for x in range(-20, 421, 8):
        for z in range(-262, 263, 8):
            for y in (0.0, 118.0):
                points.append(ArmPoint(x + 0.1, y, z + 0.1))
    return points


GRID = grid_points()


def level_points() -> list[ArmPoint]:
    """Targets with the lower or the upper arm within 0.5° of level (angle 0), where the firmware's ``acos``
    argument is within a rounding of 1; random, so off any grid."""
    fk = Kinematics((4, 10, 0))
    rng = random.Random(11)
    points = []
    while len(points) < 4000:
        near, other = rng.uniform(-0.5, 0.5), rng.uniform(-3.0, 118.0)
        lower, upper = (near, other) if rng.random() < 0.5 else (other, near)
        if 10.5 < 180 - lower - upper < 150.5:
            points.append(ArmPoint(*arm2effect(*fk.angle_to_coord(lower, upper, rng.uniform(-88, 88)))))
    return points


LEVEL = level_points()


def firmware_takes(p: ArmPoint, version: tuple[int, ...]) -> bool:
    """The firmware accepts G0 to ``p`` (no E22) and the arm ends up there."""
    kin = Kinematics(version)
    return kin.accepts(*p) and math.dist(kin.lands(*p), p) < 0.01


def refused_as_sent(lines: list[ProgramLine], versions: list[tuple[int, ...]]) -> list[str]:
    """The G0 lines some release refuses as the firmware reads them: their text parsed and solved in 32-bit
    floats (E22, NaN included), also one float32 step off in any coordinate (``mc_line`` solves the target
    again as ``current + (target - current)``), or solved to another point than the text asks for."""
    words = [G0.fullmatch(line.text).groups()[:3] for line in lines]
    xyz = [read_float32([w[i] for w in words]) for i in range(3)]
    bad = np.zeros(len(lines), dtype=bool)
    for version in versions:
        kin32 = Kinematics32(version)
        bad |= ~kin32.accepts(*xyz)
        for i in range(3):
            for way in (-np.inf, np.inf):
                nudged = list(xyz)
                nudged[i] = np.nextafter(xyz[i], np.float32(way))
                bad |= ~kin32.accepts(*nudged)
        kin = Kinematics(version)
        for k, w in enumerate(words):
            q = tuple(float(v) for v in w)
            bad[k] |= not bad[k] and not math.dist(kin.lands(*q), q) < 0.01
    return [line.text for line, b in zip(lines, bad) if b]


def as_line(p: ArmPoint, cfg: RobotConfig) -> ProgramLine:
    return ProgramLine(move_line(p, cfg), 1, "move", None, p)


@pytest.mark.parametrize("firmware", ["any", *RELEASES])
def test_the_reach_check_never_accepts_what_the_firmware_refuses(firmware):
    """Checked on what is sent: the G0's two-decimal text, read and solved by the firmware in 32-bit floats."""
    versions = list(RELEASES.values()) if firmware == "any" else [RELEASES[firmware]]
    for margin in (0.0, 2.0):
        cfg = RobotConfig(firmware=firmware, angle_margin=margin)
        accepted = [line for line in (as_line(p, cfg) for p in GRID + LEVEL) if first_unreachable([line], cfg) is None]
        wrong = refused_as_sent(accepted, versions)
        assert wrong == [], f"{len(wrong)} of {len(accepted)} accepted lines are refused or missed, e.g. {wrong[:3]}"
        assert len(accepted) > 1000
    # without a margin the check agrees with the firmware (away from its tolerances, docs/robot.md)
    cfg = RobotConfig(firmware=firmware, angle_margin=0.0)
    missed = [
        p for p in GRID
        if reach_problem(p, cfg) is not None and all(firmware_takes(p, v) for v in versions)
        and min(Kinematics(v).margin(*p) for v in versions) > FLOAT_TOLERANCE + 1e-6
        and min(abs(a) for v in versions for a in Kinematics(v).coord_to_angle(*effect2arm(*p))[:2]) > LEVEL_TOLERANCE + 1e-6
    ]
    assert missed == [], f"{len(missed)} points the firmware takes are refused, e.g. {missed[:3]}"


def test_the_level_grid_holds_targets_the_firmware_s_floats_refuse():
    """Without the level tolerance these would pass: inside every limit, yet NaN in the firmware's float32."""
    kin32 = Kinematics32((4, 10, 0))
    cfg = RobotConfig(firmware="4.10", angle_margin=0.0)
    lines = [as_line(p, cfg) for p in LEVEL]
    words = [G0.fullmatch(line.text).groups()[:3] for line in lines]
    a, b, c = kin32.angles(*(read_float32([w[i] for w in words]) for i in range(3)))
    assert np.isnan(a).sum() + np.isnan(b).sum() > 10
    # the reported target: its upper arm level to 0.0001°; its cosine rounds to 1 in float32 and past 1 in
    # Python's floats, so whether the arm answers E22 hangs on the last bit of acos's argument
    reported = ("187.31", "131.15", "174.92")
    a, b, c = kin32.angles(*(read_float32([v]) for v in reported))
    assert abs(b[0]) < 1e-3 and math.isnan(Kinematics((4, 10, 0)).coord_to_angle(*effect2arm(*map(float, reported)))[1])
    problem = reach_problem(ArmPoint(*map(float, reported)), RobotConfig(firmware="4.10"))
    assert problem is not None and "upper-arm angle" in problem and "of level" in problem, problem


def test_the_grid_covers_the_elbow_below_the_shoulder():
    """Points where 4.8.0+ computes a negative lower-arm angle: 4.10 takes those down to -4°, 4.7 drives
    the arm elsewhere; the check follows each."""
    kin = Kinematics((4, 10, 0))
    below = [p for p in GRID if kin.coord_to_angle(*effect2arm(*p))[0] < 0]
    taken = [p for p in below if firmware_takes(p, (4, 10, 0))]
    assert len(below) > 1000 and len(taken) > 100
    assert all(reach_problem(p, RobotConfig(firmware="4.10", angle_margin=0.0)) is None for p in taken
               if kin.margin(*p) > FLOAT_TOLERANCE + 1e-6
               and min(map(abs, kin.coord_to_angle(*effect2arm(*p))[:2])) > LEVEL_TOLERANCE + 1e-6)
    assert not any(firmware_takes(p, (4, 7, 0)) for p in taken)  # before 4.8.0 they land elsewhere
    assert all(reach_problem(p, RobotConfig(firmware="4.7", angle_margin=0.0)) for p in taken)


def test_the_reported_case_is_refused_where_the_firmware_refuses_it(tmp_path):
    """[robot] base_x = -0.44, tool_offset = -200: firmware 4.10 answers line 6 with E22; the check refuses
    that line (or an earlier one) before anything is sent."""
    start, steps = shipped_steps()
    cfg = RobotConfig(base_x=-0.44, tool_offset=-200.0)
    program = build_program([Rec(s["label"], s["gripper"]) for s in steps], start, cfg)
    kin = Kinematics((4, 10, 0))
    first_e22 = next(i for i, line in enumerate(program.lines, 1) if line.arm is not None and not kin.accepts(*line.arm))
    assert first_e22 == 6
    first_refused = next(i for i, line in enumerate(program.lines, 1) if line.arm is not None and reach_problem(line.arm, cfg))
    assert first_refused <= first_e22
    config = tmp_path / "case.toml"
    config.write_text("[robot]\nbase_x = -0.44\ntool_offset = -200\nclearance = 0\n")
    for mode in ((), ("--gcode",)):
        rc, out, err = cli("robot", str(SHIPPED), "--config", str(config), *mode)
        assert rc == 2 and "refused, nothing sent: step 1" in err and "lower-arm angle" in err, err


# --- the feed rate --------------------------------------------------------------------
def test_the_feed_rate_is_inside_the_protocol_s_range():
    """The protocol documents G0's F as 0~200; with F0 firmware 4.10.0 skips the move."""
    assert 0 < RobotConfig().feed_rate <= 200
    start, steps = shipped_steps()
    program = build_program([Rec(s["label"], s["gripper"]) for s in steps], start, RobotConfig())
    feeds = {float(f) for f in re.findall(r" F(\S+)", program.text)}
    assert feeds and all(0 < f <= 200 for f in feeds)
    with pytest.raises(UarmError):
        RobotConfig(feed_rate=0.0)
    with pytest.raises(UarmError):
        RobotConfig(feed_rate=201.0)


@pytest.mark.parametrize("rate", [0.001, 0.004, 0.0049])
def test_a_feed_rate_printed_as_f0_is_refused(rate):
    """In range (0, 200], yet written F0 with two decimals: firmware 4.10 would skip every move."""
    with pytest.raises(ValueError, match=r"is written F0 in the G-code"):
        RobotConfig(feed_rate=rate)


@pytest.mark.parametrize("rate", [0.005, 0.01, 0.5, 200.0])
def test_the_smallest_feed_rates_that_print_above_zero_are_accepted(rate):
    program = build_program([Rec("move", (-0.30, -0.10, 0.10))], (-0.30, -0.10, 0.14), RobotConfig(feed_rate=rate))
    feeds = {float(f) for f in re.findall(r" F(\S+)", program.text)}
    assert feeds and all(f > 0 and abs(f - rate) <= 0.005 for f in feeds)


# --- the first move -------------------------------------------------------------------
def test_the_approach_rises_crosses_and_descends_in_straight_pieces():
    start, steps = shipped_steps()
    cfg = RobotConfig()
    program = build_program([Rec(s["label"], s["gripper"]) for s in steps], start, cfg)
    for here, corners in (
        ((230.0, 40.0, 10.0), [(230.0, 40.0, 140.0), (170.0, -10.0, 140.0)]),  # low: up first
        ((200.0, 0.0, 180.0), [(200.0, 0.0, 180.0), (170.0, -10.0, 180.0), (170.0, -10.0, 140.0)]),  # high: across, down
    ):
        sent = approach(here, program, cfg)
        moves = [line.arm for line in sent.lines if line.step == 0 and line.arm is not None]
        assert moves[-1] == pytest.approx((170.0, -10.0, 140.0))
        prev = here
        for m in moves:
            assert math.dist(prev, m) <= cfg.max_segment + 1e-6
            # every piece lies on one of the legs between the corners
            legs = list(zip([here, *corners], corners))
            assert any(_on_segment(m, a, b) for a, b in legs), m
            prev = m
        assert [line.text for line in sent.lines if line.step > 0] == [line.text for line in program.lines if line.step > 0]


def _on_segment(p, a, b) -> bool:
    ab = [v - u for u, v in zip(a, b)]
    length2 = sum(c * c for c in ab)
    t = sum((pv - av) * c for pv, av, c in zip(p, a, ab)) / length2 if length2 else 0.0
    return -1e-9 <= t <= 1 + 1e-9 and math.dist(p, [av + c * t for av, c in zip(a, ab)]) < 1e-6


# --- the carry's clearance ------------------------------------------------------------
class Carry:
    def __init__(self, label, gripper, holding, obj, pose=(-0.23, -0.09, 0.0)) -> None:
        self.label, self.gripper, self.holding, self.object, self.bin = label, gripper, holding, obj, pose


def scene():
    from uarm_tui.replay.format import load_replay

    return load_replay(SHIPPED).scene


def gcode_by_hand_lifted(zero_program: list[str], lift: int) -> list[str]:
    """The shipped program with step 4 (the level carry at Z=100 into the bin) raised ``lift`` mm, by hand:
    a straight rise where step 3 ended (X170 Y10), then step 4's pieces at Z=100+lift; nothing else changes."""
    top = zero_program.index("G0 X170 Y10 Z100 F100")  # step 3's end: the carry's height
    release = zero_program.index("M2232 V0", top)
    raised = [line.replace(" Z100 ", f" Z{100 + lift} ") for line in zero_program[top + 1:release]]
    return [*zero_program[:top + 1], f"G0 X170 Y10 Z{100 + lift} F100", *raised, *zero_program[release:]]


def test_the_shipped_replay_is_lifted_3_mm_by_default(zero):
    """Its carry passes level with the rim: by default step 4 is raised 3 mm, and the listing and --gcode say so."""
    zero_program = commands(cli("robot", str(SHIPPED), "--gcode", "--config", zero, "--no-park")[1])
    rc, out, err = cli("robot", str(SHIPPED), "--gcode", "--no-park")
    assert rc == 0, err
    assert commands(out) == gcode_by_hand_lifted(zero_program, 3)
    assert err.splitlines() == [
        "uarm-tui: step 4: lifted 3.0 mm to clear the bin wall by 3 mm (the learned move passes 0.0 mm over its top)",
        "uarm-tui: step 5: releases 3.0 mm higher than the simulator, with the object wholly over the bin's opening "
        "(3.0 mm inside its walls)",
    ]
    rc, listing, err = cli("robot", str(SHIPPED))
    assert rc == 0 and err == ""
    assert "lift: step 4: lifted 3.0 mm to clear the bin wall by 3 mm" in listing
    assert re.search(r"\n +17 +4 +lift: straight up 3 mm +\(-0\.300, -0\.080, 0\.103\) +\(170\.0, 10\.0, 103\.0\) +"
                     r"G0 X170 Y10 Z103 F100\n", listing)
    for command in commands(out):
        assert command in listing
    # the default table's greedy episode is the same episode, lifted the same way
    assert cli("robot", "--gcode", "--no-park")[1] == out


def assert_shipped_refused(config: Path, problem: str) -> None:
    """Listing and --gcode both refuse the shipped replay in one line, printing nothing else."""
    for mode in ((), ("--gcode",)):
        rc, out, err = cli("robot", str(SHIPPED), "--config", str(config), *mode)
        assert rc == 2 and out == ""
        assert err == f"uarm-tui: error: {SHIPPED}: refused, nothing sent: {problem}\n"


def test_with_lifting_off_the_shipped_carry_is_refused_at_step_4(tmp_path):
    config = tmp_path / "nolift.toml"
    config.write_text("[robot]\nlift = false\n")
    assert_shipped_refused(
        config, "step 4 (move (-0.24, -0.10, 0.10)) carries the object's base 0.0 mm over the bin wall's top "
        "(at (-0.265, -0.092, 0.080) m), less than [robot] clearance = 3 mm ([robot] lift = false)",
    )
    config.write_text("[robot]\nlift = 1\n")
    rc, out, err = cli("robot", str(SHIPPED), "--config", str(config), "--gcode")
    assert rc == 2 and "robot.lift must be true or false, got 1" in err


def test_a_lift_that_leaves_the_reach_is_refused_where_the_firmware_refuses_it(tmp_path):
    """The arm 122.8 mm further back (base_x = -0.5928), 4.10 without a margin: the release point is at
    X=352.8 Y=-10, where the fake firmware takes Z=100 but answers Z=103 with E22 (the arms almost
    stretched out). The recorded program is accepted; the 3 mm lift it needs is refused."""
    kin = Kinematics((4, 10, 0))
    assert kin.accepts(352.8, -10.0, 100.0) and not kin.accepts(352.8, -10.0, 103.0)  # the fake firmware's own answer
    config = tmp_path / "far.toml"
    far = '[robot]\nfirmware = "4.10"\nangle_margin = 0\nbase_x = -0.5928\n'
    config.write_text(far + "clearance = 0\n")
    rc, out, err = cli("robot", str(SHIPPED), "--config", str(config), "--gcode", "--no-park")
    assert rc == 0 and "G0 X352.8 Y-10 Z100 F100" in out.splitlines()
    g0 = re.compile(rf"G0 X({NUMBER}) Y({NUMBER}) Z({NUMBER}) ")
    assert all(kin.accepts(*map(float, m.groups())) for m in map(g0.match, out.splitlines()) if m)
    config.write_text(far)  # the default clearance, 3 mm
    assert_shipped_refused(
        config, "step 4 (move (-0.24, -0.10, 0.10)) needs a lift of 3 mm to clear the bin wall by 3 mm, but then "
        "step 4 (move (-0.24, -0.10, 0.10) lifted 3 mm [4/4]) goes to X=352.8 Y=-10.0 Z=103.0 mm, out of the "
        "Swift Pro's reach: angle between the arms 151.5° outside [10.01°, 150.99°] (firmware 4.8-4.10)",
    )


def test_a_carry_that_already_clears_is_not_lifted(tmp_path):
    """With clearance 0 the recorded carry is enough: the program is the recorded one, byte for byte (worked
    out by hand from the replay file, one G0 per move)."""
    config = tmp_path / "plain.toml"
    config.write_text("[robot]\nclearance = 0\nmax_segment = 0\ngrip_wait = 0\n")
    start, steps = shipped_steps()

    def g0(p):  # the default base at (-0.47, -0.09), facing the scene's +x
        return f"G0 X{mm((p[0] + 0.47) * 1000)} Y{mm((p[1] + 0.09) * 1000)} Z{mm(p[2] * 1000)} F100"

    by_hand = ["M2232 V0", g0(start)]
    by_hand += [{"engage": "M2232 V1", "disengage": "M2232 V0"}.get(s["label"]) or g0(s["gripper"]) for s in steps]
    # then the park, by hand: straight up from the last target to the start pose's height, across to the start pose
    last = next(s["gripper"] for s in reversed(steps) if s["label"] not in ("engage", "disengage"))
    safe = max(last[2], start[2])
    by_hand += [g0((last[0], last[1], safe)), g0((start[0], start[1], safe))] + ([g0(start)] if start[2] < safe else [])
    rc, out, err = cli("robot", str(SHIPPED), "--gcode", "--config", str(config))
    assert rc == 0 and err == ""
    assert commands(out) == by_hand
    assert by_hand[-2:] == ["G0 X230 Y-10 Z140 F100", "G0 X170 Y-10 Z140 F100"]  # from (230, -10, 100)


def test_clearance_is_measured_from_the_object_s_base_to_the_rim():
    s = scene()  # bin at (-0.23, -0.09), outer half-size 0.025, rim at 0.08; object radius 0.007, height 0.04
    grab = Carry("engage", (-0.30, -0.10, 0.02), True, (-0.30, -0.10, 0.0))

    def carried(z_tip: float, to=(-0.23, -0.09)) -> list:
        """Grab, lift straight up to ``z_tip``, carry level to ``to``."""
        lift = Carry("move", (-0.30, -0.10, z_tip), True, (-0.30, -0.10, z_tip - 0.02))
        return [grab, lift, Carry("move", (to[0], to[1], z_tip), True, (to[0], to[1], z_tip - 0.02))]

    start = (-0.30, -0.10, 0.14)
    over = carried(0.105)  # the base 5 mm over the rim all the way into the middle of the bin
    assert first_shortfall(over, start, s, 0.003) is None
    short = first_shortfall(over, start, s, 0.006)
    assert short is not None and short.step == 3 and short.gap == pytest.approx(0.005)
    # a low carry that stays 20 mm outside the bin's outline is clear whatever the height
    beside = carried(0.03, to=(-0.30, -0.03))
    assert first_shortfall(beside, start, s, 0.003) is None
    # the same carry ending 1 mm short of the wall's outline (object's edge): closer than 3 mm, and low
    edge = -0.23 - 0.025 - 0.007 - 0.001
    near = carried(0.03, to=(edge, -0.09))
    assert first_shortfall(near, start, s, 0.003) is not None
    assert first_shortfall(near, start, s, 0.0005) is None


# --- lifting a carry that misses the clearance (uarm_tui/robot/lift.py) --------------------
GRAB = Carry("engage", (-0.30, -0.10, 0.02), True, (-0.30, -0.10, 0.0))
START = (-0.30, -0.10, 0.14)


def held(x: float, y: float, z_tip: float) -> Carry:
    """A move with the cylinder held, its base 20 mm below the tip (as grasped in the shipped scene)."""
    return Carry("move", (x, y, z_tip), True, (x, y, z_tip - 0.02))


def release(x: float, y: float) -> Carry:
    return Carry("disengage", None, False, (x, y, 0.0))


def test_the_lift_is_the_smallest_whole_mm_and_only_where_needed():
    """Base 1.5 mm over the rim (worked out: tip 0.1015 - 0.02 - 0.08): a 3 mm clearance needs 1.5 mm, so 2 whole mm.
    The next move, straight down into the middle of the bin, already clears: it keeps its target."""
    s = scene()
    steps = [GRAB, held(-0.30, -0.10, 0.1015), held(-0.23, -0.09, 0.1015), held(-0.23, -0.09, 0.09), release(-0.23, -0.09)]
    plan = plan_lifts(steps, START, s, 0.003)
    assert [(lift.step, lift.mm) for lift in plan.lifts] == [(3, 2)]
    assert plan.lifts[0].gap == pytest.approx(0.0015)
    assert plan.releases == ()  # the release follows the unlifted move 4: at the recorded height
    assert first_shortfall(steps, START, s, 0.003, {3: 1.0}) is not None  # 1 mm is not enough
    assert first_shortfall(steps, START, s, 0.003, {3: 2.0}) is None
    cfg = RobotConfig(grip_wait=0.0, max_segment=0.0)
    lines = [line.text for line in build_program(steps, START, cfg, plan.by_step()).lines]
    # by hand: rise 2 mm where step 3 starts (X170 Y-10), carry at Z=103.5 to the bin's middle (X240 Y0), then
    # step 4 from there straight down to its own target, Z=90
    assert lines == [
        "M2232 V0", "G0 X170 Y-10 Z140 F100", "M2232 V1", "G0 X170 Y-10 Z101.5 F100",
        "G0 X170 Y-10 Z103.5 F100", "G0 X240 Y0 Z103.5 F100", "G0 X240 Y0 Z90 F100", "M2232 V0",
    ]


def test_a_carry_that_clears_gives_no_lift_and_the_same_program():
    s = scene()
    steps = [GRAB, held(-0.30, -0.10, 0.105), held(-0.23, -0.09, 0.105), release(-0.23, -0.09)]  # 5 mm over the rim
    plan = plan_lifts(steps, START, s, 0.003)
    assert plan.lifts == () and plan.releases == ()
    cfg = RobotConfig()
    assert build_program(steps, START, cfg, plan.by_step()).text == build_program(steps, START, cfg).text


def test_a_raised_release_is_checked_against_the_bin_s_opening():
    s = scene()  # the opening is 40 mm square around (-0.23, -0.09); the cylinder is 14 mm across
    inside = [GRAB, held(-0.30, -0.10, 0.10), held(-0.24, -0.10, 0.10), release(-0.24, -0.10)]
    plan = plan_lifts(inside, START, s, 0.003)
    assert [(r.step, r.mm) for r in plan.releases] == [(4, pytest.approx(3.0))]
    assert plan.releases[0].spare == pytest.approx(0.020 - 0.010 - 0.007)  # inner half-size - offset - radius
    # released over the wall: 15 mm off the centre, so the cylinder's edge is 2 mm beyond the inner wall
    over = [GRAB, held(-0.30, -0.10, 0.10), held(-0.215, -0.09, 0.10), release(-0.215, -0.09)]
    with pytest.raises(CannotLift) as caught:
        plan_lifts(over, START, s, 0.003)
    assert str(caught.value).startswith("step 3 (move) needs a lift of 3 mm to clear the bin wall by 3 mm, but the "
                                        "release at step 4 is then 3.0 mm higher where the object is not wholly over")


def test_a_carry_starting_low_beside_the_wall_cannot_be_lifted():
    """Grasped 1 mm from the wall's outline (not touching it) and carried straight up beside it: rising straight
    up from the grasp still passes the wall within 3 mm below its top, so no lift helps."""
    s = scene()
    x = -0.23 - 0.025 - 0.007 - 0.001
    down = Carry("move", (x, -0.09, 0.02), False, (x, -0.09, 0.0))  # nothing held yet: not checked
    grab = Carry("engage", (x, -0.09, 0.02), True, (x, -0.09, 0.0))
    steps = [down, grab, held(x, -0.09, 0.12)]
    with pytest.raises(CannotLift) as caught:
        plan_lifts(steps, (x, -0.09, 0.14), s, 0.003)
    assert str(caught.value).startswith("step 3 (move) starts with the object's base at (-0.263, -0.090, 0.000) m")


def test_a_grasp_that_a_lift_would_raise_is_refused():
    """Released in the bin after a lifted carry and grasped again on the spot: that grasp would close 3 mm
    higher than learned, so the lift is refused rather than change it."""
    s = scene()
    steps = [GRAB, held(-0.30, -0.10, 0.10), held(-0.24, -0.10, 0.10), release(-0.24, -0.10),
             Carry("engage", (-0.24, -0.10, 0.10), False, (-0.24, -0.10, 0.0))]
    with pytest.raises(CannotLift) as caught:
        plan_lifts(steps, START, s, 0.003)
    assert str(caught.value).endswith("but the grasp at step 5 would then close 3.0 mm higher than in the simulator")


def test_a_carry_through_the_wall_is_refused_not_lifted():
    """Carried with its base 30 mm below the rim into the bin: the simulator's cylinder struck the wall there
    (a displaced bin, a failed episode); lifting it over would run another episode than the learned one."""
    s = scene()
    steps = [GRAB, held(-0.30, -0.10, 0.07), held(-0.23, -0.09, 0.07), release(-0.23, -0.09)]
    with pytest.raises(CannotLift) as caught:
        plan_lifts(steps, START, s, 0.003)
    assert str(caught.value) == (
        "step 3 (move) carries the object's base 30.0 mm below the bin wall's top where it overlaps the wall: the "
        "simulator's object struck the bin there, and a lift would change the episode"
    )


# --- a cautious first run: --feed, the park, the warning at the top of --gcode ----------------
def test_feed_overrides_the_config_s_feed_rate(tmp_path):
    config = tmp_path / "fast.toml"
    config.write_text("[robot]\nfeed_rate = 150\n")
    rc, out, err = cli("robot", str(SHIPPED), "--config", str(config), "--feed", "20", "--gcode")
    assert rc == 0, err
    feeds = [line.rsplit(" ", 1)[1] for line in commands(out) if line.startswith("G0 ")]
    assert feeds and set(feeds) == {"F20"}
    rc, out, err = cli("robot", str(SHIPPED), "--feed", "12.5")
    assert rc == 0 and "feed F12.5 (joint-space rate)" in out


@pytest.mark.parametrize(
    "value, message",
    [
        ("0", "argument --feed: must be in (0, 200], got 0"),
        ("250", "argument --feed: must be in (0, 200], got 250"),
        ("0.004", "argument --feed: 0.004 is written F0 in the G-code (two decimals)"),
        ("fast", "argument --feed: must be a number in (0, 200], got 'fast'"),
    ],
)
def test_a_bad_feed_is_one_line(value, message):
    rc, out, err = cli("robot", str(SHIPPED), "--feed", value, "--gcode")
    assert rc == 2 and out == ""
    assert message in err and err.count("error:") == 1, err


def test_gcode_warns_at_the_top_that_the_first_g0_is_unsplit():
    """A G-code comment: the firmware ignores a line that starts with none of $ # G M P S (receive_cmd_line)."""
    rc, out, err = cli("robot", str(SHIPPED), "--gcode")
    assert rc == 0, err
    lines = out.splitlines()
    comments = lines[:lines.index(next(x for x in lines if not x.startswith(";")))]
    first = " ".join(c.removeprefix("; ") for c in comments)
    assert "unsplit" in first and "start pose" in first
    assert all(c.startswith("; ") and c[2] not in "$#GMPS" and len(c) <= 78 for c in comments)
    assert commands(out)[:3] == ["M2232 V0", "G2004 P500", "G0 X170 Y-10 Z140 F100"]  # that first G0


def test_the_program_parks_at_the_start_pose_straight_up_across_and_down():
    """From the release at (230, -10, 103) mm: up to the start pose's Z=140, across to (170, -10); each piece
    on one of the two legs, at most max_segment long, the last one the start pose's own line."""
    rc, out, err = cli("robot", str(SHIPPED), "--gcode")
    assert rc == 0, err
    program = commands(out)
    release = len(program) - 1 - program[::-1].index("M2232 V0")
    assert program[release + 1] == "G2004 P500"
    parked = [tuple(float(v) for v in re.findall(rf"[XYZ]({NUMBER})", line)) for line in program[release + 2:]]
    assert parked[-1] == (170.0, -10.0, 140.0) and program[-1] == program[2]  # the start pose's line
    legs = [((230.0, -10.0, 103.0), (230.0, -10.0, 140.0)), ((230.0, -10.0, 140.0), (170.0, -10.0, 140.0))]
    here = (230.0, -10.0, 103.0)
    for p in parked:
        assert any(_on_segment(p, a, b) for a, b in legs), p
        assert math.dist(here, p) <= 20.0 + 1e-6
        here = p
    rc, listing, err = cli("robot", str(SHIPPED))
    assert f"park: lines {release + 3}-{len(program)} take the arm from the last target straight up to Z=140" in listing


def test_no_park_ends_the_program_at_the_release():
    rc, out, err = cli("robot", str(SHIPPED), "--gcode", "--no-park")
    assert rc == 0, err
    assert commands(out)[-2:] == ["M2232 V0", "G2004 P500"]
    assert "park: none (--no-park)" in cli("robot", str(SHIPPED), "--no-park")[1]


def test_a_park_out_of_reach_is_refused_naming_no_park(tmp_path):
    """The arm far back (X=352.8 at the release): rising to Z=140 there leaves 4.10's reach."""
    config = tmp_path / "far.toml"
    config.write_text('[robot]\nfirmware = "4.10"\nangle_margin = 0\nbase_x = -0.5928\nclearance = 0\n')
    rc, out, err = cli("robot", str(SHIPPED), "--config", str(config), "--gcode")
    assert rc == 2 and out == ""
    assert err.startswith(f"uarm-tui: error: {SHIPPED}: refused, nothing sent: the park after the last step fails "
                          "(--no-park leaves the arm where the episode ends): step 5 (park: up to Z=140")
    assert err.count("\n") == 1


def test_an_episode_ending_with_the_object_held_is_not_parked():
    """The park would carry the object along a path the clearance check never saw."""
    from types import SimpleNamespace

    from uarm_tui.commands.robot import _park

    cfg = RobotConfig()
    steps = [Rec("move", (-0.30, -0.10, 0.02)), Rec("engage", None, True), Rec("move", (-0.30, -0.10, 0.08), True)]
    program = build_program(steps, (-0.30, -0.10, 0.14), cfg)
    same, note = _park(program, SimpleNamespace(steps=steps, source=Path("x")), cfg, True)
    assert same == program and note.startswith("none: the episode ends holding the object")
    steps.append(Rec("disengage", None, False))
    program = build_program(steps, (-0.30, -0.10, 0.14), cfg)
    parked, note = _park(program, SimpleNamespace(steps=steps, source=Path("x")), cfg, True)
    assert parked.lines[:len(program.lines)] == program.lines and parked.lines[-1].arm == program.lines[2].arm
