"""``uarm-tui robot --object X,Y --bin X,Y``: a layout measured in the arm's frame, run by a table's policy.

The uniform scene (scenes/anywhere.toml) needs a function learner. Training one
until it succeeds takes minutes, so the table here is a linear-q trained 3
episodes (a real file, loaded as a user's would be), and for the episodes that
must succeed its agent is replaced by :class:`PlanAgent`, which plays the exact
solver's plan for the layout, looked up by the observation it is shown: an
observation of any other layout is not in its plan and fails the test, so the
command must really have put the simulator in the measured layout. The
expected positions come from the inputs (the measured mm, the scene's lattice
and capture), never from the program under test.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import cli
from robot_firmware import FakeFirmware
from uarm_tui.learn.solver import solve
from uarm_tui.learn.storage import load_table
from uarm_tui.robot.config import RobotConfig
from uarm_tui.robot.transform import ArmPoint, scene_xy, to_arm, to_scene
from uarm_tui.sim.factory import sampled_env

ROOT = Path(__file__).resolve().parent.parent
ANYWHERE = ROOT / "scenes" / "anywhere.toml"


def one_error_line(rc: int, out: str, err: str) -> str:
    assert rc == 2 and out == "", (rc, out, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("uarm-tui: error: "), err
    return lines[0]


def commands(out: str) -> list[str]:
    return [line for line in out.splitlines() if not line.startswith(";")]


# --- the inverse of the scene -> arm map --------------------------------------------


def test_measured_points_map_back_through_the_forward_transform():
    rng = random.Random(33)
    for _ in range(300):
        cfg = RobotConfig(
            base_x=rng.uniform(-2, 2), base_y=rng.uniform(-2, 2), rotation=rng.uniform(-180, 180),
            tool_offset=rng.uniform(-200, 200),
        )
        x_mm, y_mm = rng.uniform(-400, 400), rng.uniform(-400, 400)
        x, y = scene_xy(x_mm, y_mm, cfg)
        back = to_arm((x, y, rng.uniform(0, 0.2)), cfg)  # any height: seen from above, z plays no part
        assert (back.x, back.y) == pytest.approx((x_mm, y_mm), abs=1e-9)
        p = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0, 0.3))  # and the other way round
        a = to_arm(p, cfg)
        assert scene_xy(a.x, a.y, cfg) == pytest.approx(p[:2], abs=1e-12)
        assert to_scene(ArmPoint(*a), cfg) == pytest.approx(p, abs=1e-12)


def test_the_inverse_by_hand():
    """Facing the scene's +y from (-0.26, -0.29): a point 200 mm ahead and 30 mm to the left is at
    (-0.26 - 0.03, -0.29 + 0.2) in the scene."""
    cfg = RobotConfig(base_x=-0.26, base_y=-0.29, rotation=90)
    assert scene_xy(200, 30, cfg) == pytest.approx((-0.29, -0.09), abs=1e-12)


# --- a uniform scene ------------------------------------------------------------------


@pytest.fixture(scope="module")
def anywhere_table(tmp_path_factory) -> Path:
    """A linear-q table of scenes/anywhere.toml, 3 episodes old (its greedy episodes fail)."""
    out = tmp_path_factory.mktemp("anywhere")
    rc, _, err = cli(
        "train", "--agent", "linear-q", "--config", str(ANYWHERE), "--episodes", "3", "--max-actions", "30",
        "--out-dir", str(out), "--name", "lq", "--no-replays", "--quiet",
    )
    assert rc == 0, err
    return out / "lq.npz"


class PlanAgent:
    """Plays a solver's plan: the action for each observation of the planned layout's episode."""

    def __init__(self, plan: dict[bytes, int], n_actions: int) -> None:
        self.plan, self.n = plan, n_actions
        self.values = self  # run_episode records every step's action values

    def action_values(self, obs) -> np.ndarray:
        return np.zeros(self.n)

    def greedy(self, obs) -> int:
        assert key(obs) in self.plan, "an observation outside the planned layout's episode"
        return self.plan[key(obs)]


def key(obs) -> object:
    """An observation as a dict key: a code, or a feature vector's float32 bytes."""
    return int(obs) if np.ndim(obs) == 0 else np.asarray(obs, dtype=np.float32).tobytes()


def plan_of(env, k: int) -> tuple[dict, dict, int]:
    """Layout ``k`` of ``env``, and the exact solver's plan for it by observation."""
    code = env.layout_start_obs(k)
    plan = {}
    for action in solve(env, layout=k).actions:
        plan[key(env.observe(code))] = action
        code = env.transition(code, action).obs
    return env.layouts[k], plan, env.action_space.n


def planned(table: Path, seed: int, k: int) -> tuple[dict, dict, int]:
    """Layout ``k`` of layouts drawn with ``seed`` for the table's (uniform) scene, and its plan."""
    return plan_of(sampled_env(load_table(table).scene, k + 1, seed), k)


@pytest.fixture()
def plan_agent(monkeypatch, anywhere_table):
    """The table's agent replaced by one playing the plan of layout 2 drawn with seed 7; the layout."""
    layout, plan, n = planned(anywhere_table, 7, 2)
    monkeypatch.setattr("uarm_tui.learn.agents.make_agent", lambda *a, **k: PlanAgent(plan, n))
    return layout


def measured(layout: dict, cfg: RobotConfig = RobotConfig()) -> tuple[str, str, tuple[float, float]]:
    """``--object`` and ``--bin`` as a user would measure the layout (mm, to a micrometre), and the object's mm."""
    obj, bin_ = (to_arm((*layout[name], 0.0), cfg) for name in ("object", "bin"))
    return f"{obj.x:.3f},{obj.y:.3f}", f"{bin_.x:.3f},{bin_.y:.3f}", (round(obj.x, 3), round(obj.y, 3))


def test_the_fingers_close_on_the_lattice_within_capture_of_the_measured_object(anywhere_table, plan_agent, tmp_path):
    """On the fake arm: the gripper closes at a lattice xy within the scene's capture of the measured object
    (not on the object itself), and opens with the object wholly over the measured bin's opening."""
    pytest.importorskip("serial")
    scene = load_table(anywhere_table).scene
    obj_arg, bin_arg, obj_mm = measured(plan_agent)
    cfg = tmp_path / "quick.toml"
    cfg.write_text("[robot]\ngrip_wait = 0\n")
    closes, opens = [], []

    def on_line(n: int, command: str) -> None:  # the pose then is where the previous G0 left the arm
        (closes if command == "M2232 V1" else opens if command == "M2232 V0" else []).append(fw.pose)

    with FakeFirmware(on_line=on_line) as fw:
        rc, out, err = cli(
            "robot", "--table", str(anywhere_table), "--object", obj_arg, "--bin", bin_arg, "--config", str(cfg),
            "--port", fw.path, "--startup-wait", "5", "--timeout", "5",
        )
    assert rc == 0, err
    assert out.rstrip().endswith("lines acknowledged") and not fw.gripping
    assert len(closes) == 1, closes
    x, y, _ = closes[0]
    off = math.dist((x, y), obj_mm)
    assert off <= scene.gripper.capture * 1000 + 0.01, off  # + the G0 line's two decimals
    assert off > 0.5  # this layout's object is off the lattice: the fingers close beside it
    sx, sy = scene_xy(x, y, RobotConfig())
    (x0, _), (y0, _), _ = scene.ranges()
    for v, origin in ((sx, x0), (sy, y0)):
        cells = (v - origin) / scene.step
        assert abs(cells - round(cells)) < 1e-3, (v, cells)  # a lattice xy (to the G0 line's 0.01 mm)
    # the nearest lattice xy, worked out from the object's scene position: here the only one within capture
    nearest = [o + round((v - o) / scene.step) * scene.step for v, o in zip(plan_agent["object"], (x0, y0))]
    assert (sx, sy) == pytest.approx(nearest, abs=1e-5)
    bx, by = (float(v) for v in bin_arg.split(","))
    ox, oy, _ = opens[-1]
    b = scene.bin
    inner = (b.half_width - b.wall) * 1000, (b.half_depth - b.wall) * 1000
    assert abs(ox - bx) + scene.object.radius * 1000 <= inner[0] + 0.01
    assert abs(oy - by) + scene.object.radius * 1000 <= inner[1] + 0.01


def test_the_listing_names_the_measured_layout(anywhere_table, plan_agent):
    obj_arg, bin_arg, _ = measured(plan_agent)
    actions = len(planned(anywhere_table, 7, 2)[1])
    rc, out, err = cli("robot", "--table", str(anywhere_table), "--object", obj_arg, "--bin", bin_arg)
    assert rc == 0, err
    first = out.splitlines()[0]
    assert f"greedy episode in the measured layout (object ({obj_arg.replace(',', ', ')}) mm" in first
    assert f": {actions} actions, success" in first  # the solver's plan, played out


def test_a_failing_greedy_episode_is_refused_and_nothing_is_sent(anywhere_table):
    """The real 3-episode linear-q: its greedy episode in a valid layout is truncated, so nothing is sent."""
    pytest.importorskip("serial")
    layout, _, _ = planned(anywhere_table, 7, 2)
    obj_arg, bin_arg, _ = measured(layout)
    with FakeFirmware() as fw:
        rc, out, err = cli(
            "robot", "--table", str(anywhere_table), "--object", obj_arg, "--bin", bin_arg, "--port", fw.path,
            "--startup-wait", "5",
        )
    line = one_error_line(rc, out, err)
    assert line.startswith(f"uarm-tui: error: {anywhere_table}: refused, nothing sent: the greedy episode in the measured")
    assert "does not succeed: truncated after 30 actions (return -30); the arm would repeat it" in line
    assert fw.received == [] and fw.replies == []  # the port was never opened (no banner)


def test_a_uniform_table_without_a_measured_layout_is_refused(anywhere_table):
    """Its greedy episode would start in a layout drawn at random, which nobody laid out on the table."""
    line = one_error_line(*cli("robot", "--table", str(anywhere_table), "--gcode"))
    assert line == (
        f"uarm-tui: error: {anywhere_table}: this table's scene draws a new layout every episode ([scene.layout] "
        "uniform): give --object X,Y and --bin X,Y, where they stand (mm in the arm's base frame)"
    )


def test_an_invalid_measured_layout_is_refused_in_one_line(anywhere_table):
    t = str(anywhere_table)
    # the bin where the object stands (the object at (-0.26, -0.10): 210, -10 mm in the default frame)
    line = one_error_line(*cli("robot", "--table", t, "--object", "210,-10", "--bin", "212,-10", "--gcode"))
    assert "refused, nothing sent: the measured layout cannot be played: the bin is too close to the object" in line
    assert "object (210, -10) mm = (-0.2600, -0.1000) m" in line
    # the object beyond the scene's range: 100 mm ahead is x = -0.37 m, the range starts at -0.34 + radius
    line = one_error_line(*cli("robot", "--table", t, "--object", "100,-10", "--bin", "250,-10", "--gcode"))
    assert "the object at (-0.37, -0.1) is outside its range x -0.333..-0.187" in line


def test_a_part_the_scene_fixes_must_be_measured_where_the_scene_has_it(tmp_path):
    """anywhere.toml with the bin fixed at (-0.21, -0.10), i.e. (260, -10) mm in the default frame: 17 mm off
    is refused; 1.4 mm off is accepted (and the 2-episode table's greedy episode then fails, refused as such)."""
    scene = tmp_path / "fixed-bin.toml"
    scene.write_text(ANYWHERE.read_text().replace('bin = "uniform"', 'bin = "fixed"'))
    rc, _, err = cli(
        "train", "--agent", "linear-q", "--config", str(scene), "--episodes", "2", "--max-actions", "30",
        "--out-dir", str(tmp_path), "--name", "fb", "--no-replays", "--quiet",
    )
    assert rc == 0, err
    t = str(tmp_path / "fb.npz")
    line = one_error_line(*cli("robot", "--table", t, "--object", "168.435,-32.426", "--bin", "248,-22", "--gcode"))
    assert "the scene's bin is fixed at (-0.2100, -0.1000) m, and the measured bin is 17.0 mm from it (more than 2 mm" in line
    line = one_error_line(*cli("robot", "--table", t, "--object", "168.435,-32.426", "--bin", "261,-11", "--gcode"))
    assert "the greedy episode in the measured layout" in line and "does not succeed" in line


# --- a lattice scene, and misuse ----------------------------------------------------------


def test_a_lattice_layout_measured_within_2_mm_runs_the_tables_episode():
    """The shipped table's one layout: the object at (-0.30, -0.10), the bin at (-0.23, -0.09) in the scene,
    (170, -10) and (240, 0) mm in the default frame; measured 1.5 mm off, it is the same program."""
    default = cli("robot", "--gcode")
    assert default[0] == 0 and len(commands(default[1])) > 10
    assert cli("robot", "--object", "170,-10", "--bin", "240,0", "--gcode") == default
    assert cli("robot", "--object", "171.5,-10", "--bin", "240,-1.5", "--gcode") == default


def test_a_lattice_scene_with_several_layouts_plays_the_one_measured(tmp_path, monkeypatch):
    """The default scene with [scene.layout] object = "random": 4 layouts, the object at x -0.30 or -0.28 and
    y -0.10 or -0.08 (170 or 190, -10 or 10 mm). Measured at (190, -10) mm, the episode is layout 2's, and the
    fingers close over that point (the lattice object stands on it)."""
    from uarm_tui.sim.factory import make_env

    (tmp_path / "random.toml").write_text('[scene.layout]\nobject = "random"\n')
    rc, _, err = cli(
        "train", "--config", str(tmp_path / "random.toml"), "--episodes", "2", "--out-dir", str(tmp_path), "--name", "r",
        "--no-replays", "--quiet",
    )
    assert rc == 0, err
    env = make_env(load_table(tmp_path / "r.npz").scene)
    k = next(i for i, info in enumerate(env.layouts) if info["object"] == pytest.approx((-0.28, -0.10)))
    _, plan, n = plan_of(env, k)
    monkeypatch.setattr("uarm_tui.learn.agents.make_agent", lambda *a, **kw: PlanAgent(plan, n))
    t = str(tmp_path / "r.npz")
    rc, out, err = cli("robot", "--table", t, "--object", "190.5,-10", "--bin", "240,0")
    assert rc == 0, err
    assert f"the scene's layout {k}, 0.5 mm from the measured one): {len(plan)} actions, success" in out.splitlines()[0]
    rc, out, err = cli("robot", "--table", t, "--object", "190.5,-10", "--bin", "240,0", "--gcode")
    program = commands(out)
    close = program.index("M2232 V1")
    assert program[close - 1].startswith("G0 X190 Y-10 ")
    # none measured: the first layout every time (it was drawn by an unseeded generator; the plan agent
    # plays only layout 0's episode, so any other layout fails it)
    _, first_plan, n0 = plan_of(env, 0)
    monkeypatch.setattr("uarm_tui.learn.agents.make_agent", lambda *a, **kw: PlanAgent(first_plan, n0))
    for _ in range(4):
        rc, out, err = cli("robot", "--table", t, "--gcode")
        assert rc == 0, err


def test_a_lattice_layout_measured_off_is_refused_naming_the_nearest():
    line = one_error_line(*cli("robot", "--object", "173,-10", "--bin", "240,0", "--gcode"))
    assert "refused, nothing sent: this scene's layouts are on its lattice, and none of its 1 has the object and the bin within 2 mm" in line
    assert "nearest: layout 0, object (-0.3000, -0.1000) m, bin (-0.2300, -0.0900) m, 3.0 mm off" in line


def test_misuse_is_one_line():
    shipped = str(ROOT / "replays" / "default-test.jsonl")
    line = one_error_line(*cli("robot", "--object", "170,-10", "--gcode"))
    assert line == "uarm-tui: error: --object and --bin go together: measure both (mm in the arm's base frame)"
    line = one_error_line(*cli("robot", shipped, "--object", "170,-10", "--bin", "240,0"))
    assert line.endswith("--object and --bin run a table's greedy episode (--table): a replay brings its own layout")
    for bad in ("170", "170,-10,3", "a,b", "nan,1", "1e9,0"):
        rc, out, err = cli("robot", "--object", bad, "--bin", "240,0")
        assert rc == 2 and out == "" and "argument --object: " in err and "Traceback" not in err
