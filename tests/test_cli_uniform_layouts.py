"""``uarm-tui test --layouts N [--layout-seed S] [--noise MM,...]`` on a uniform scene (issue 33).

No learner is trained: the table is a one-episode linear-q file (so the command
loads a real table for a real scene), and the policy the command plays is a
stand-in put where the run makes its learner: an oracle that plays the exact
solver's actions for the layout whose start observation it sees, one that always
engages, and a deterministic hash of the observation (a policy that reacts to
every component of what it is told).
"""

from __future__ import annotations

import json
import math
import zlib
from pathlib import Path

import pytest

from tests.cli_helpers import cli
from uarm_tui.commands.greedy_test_stats import Z95, wilson_interval

ROOT = Path(__file__).resolve().parents[1]
N = 6  # sampled layouts per run: enough for a rate, fast to solve (~3 ms each)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """scenes/anywhere.toml with a check sample of 3, a one-episode linear-q table of
    it, and that run's ``--json`` summary."""
    d = tmp_path_factory.mktemp("uniform")
    config = d / "anywhere.toml"
    config.write_text((ROOT / "scenes" / "anywhere.toml").read_text().replace("checks = 60", "checks = 3"))
    rc, out, err = cli("train", "--agent", "linear-q", "--config", str(config), "--episodes", "1",
                       "--out-dir", str(d), "--name", "t", "--no-replays", "--json")
    assert rc == 0, err
    return config, d / "t.npz", json.loads(out)


@pytest.fixture(scope="module")
def files(trained):
    return trained[:2]


def test_a_continuous_runs_summary_counts_views_from_the_gripper_not_states(trained):
    """No exact state repeats between drawn episodes, so the count a function learner
    keeps there is of the views from the gripper it first tried; the summary says so."""
    summary = trained[2]
    assert summary["visited_what"] == "views from the gripper" and summary["visited_states"] > 0


def scene_of(config):
    from uarm_tui.sim.factory import load_scene

    return load_scene(config)


class Oracle:
    """Plays the solver's optimal actions for the layout whose start observation it is
    shown (exactly that one: a told position off by any amount matches none), else engages."""

    def __init__(self, env):
        from uarm_tui.learn.solver import solve_layouts

        self.env = env
        self.engage = [env.action_label(a) for a in range(env.action_space.n)].index("engage")
        self.plans = {
            env.observe(env.layout_start_obs(o.index)).tobytes(): o.optimum.actions for o in solve_layouts(env)
        }
        self.plan, self.i = (), 0

    def greedy(self, obs):
        if self.env.steps == 0:  # a new episode: which layout is it told it is on?
            self.plan, self.i = self.plans.get(obs.tobytes(), ()), 0
        if self.i < len(self.plan):
            self.i += 1
            return self.plan[self.i - 1]
        return self.engage


class Engager(Oracle):
    def greedy(self, obs):
        return self.engage


class Hashed:
    """A deterministic function of the whole observation; keeps every episode's observations."""

    def __init__(self, env):
        self.env, self.n, self.seen = env, int(env.action_space.n), []

    def greedy(self, obs):
        if self.env.steps == 0:
            self.seen.append([])
        self.seen[-1].append(obs.tobytes())
        return zlib.crc32(obs.tobytes()) % self.n


def play_with(monkeypatch, policy):
    """The run makes ``policy(env)`` instead of the table's learner; returns the made ones."""
    import uarm_tui.learn.run as run

    made = []

    def make(name, values, config, env=None, seed=0):
        made.append(policy(env))
        return made[-1]

    monkeypatch.setattr(run, "make_agent", make)
    return made


def run_test(files, *args):
    config, table = files
    return cli("test", "--config", str(config), "--table", str(table), *args)


def report(files, *args):
    rc, out, err = run_test(files, *args, "--json")
    assert rc == 0, err
    return json.loads(out)


# --- the interval ----------------------------------------------------------------
@pytest.mark.parametrize("k, n, lo, hi", [
    # Newcombe (1998), "Two-sided confidence intervals for the single proportion", Table II, method 3 (score)
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718),
    (5, 10, 0.2366, 0.7634),
])
def test_wilson_interval_matches_the_published_values(k, n, lo, hi):
    assert wilson_interval(k, n) == pytest.approx((lo, hi), abs=5e-5)


@pytest.mark.parametrize("n", [1, 10, 1000])
def test_wilson_interval_ends_have_closed_forms(n):
    """At 0 successes the upper end is z^2/(n+z^2); at n the lower end is n/(n+z^2)."""
    z2 = Z95 * Z95
    assert wilson_interval(0, n) == (0.0, pytest.approx(z2 / (n + z2)))
    assert wilson_interval(n, n) == (pytest.approx(n / (n + z2)), 1.0)


@pytest.mark.parametrize("k, n", [(-1, 5), (6, 5), (0, 0)])
def test_wilson_interval_refuses_impossible_counts(k, n):
    with pytest.raises(ValueError):
        wilson_interval(k, n)


# --- sampled layouts -------------------------------------------------------------
def test_the_oracle_succeeds_everywhere_at_the_optimum(files, monkeypatch):
    from uarm_tui.sim.factory import sampled_env

    play_with(monkeypatch, Oracle)
    r = report(files, "--layouts", str(N), "--layout-seed", "5")
    assert (r["set"], r["count"], r["layout_seed"]) == ("sampled", N, 5)
    assert r["success_rate"] == 1.0 and r["optimal_rate"] == 1.0
    assert r["mean_action_ratio"] == 1.0 and r["action_ratio"] == 1.0 and r["mean_extra_actions"] == 0
    assert r["success_interval"] == [pytest.approx(N / (N + Z95 * Z95), abs=1e-4), 1.0]
    assert r["worst"] == [] and r["noise"] is None
    drawn = sampled_env(scene_of(files[0]), N, 5).layouts  # the layouts are sampled_env's, in its order
    assert [(tuple(x["object"]), tuple(x["bin"])) for x in r["layouts"]] == [(d["object"], d["bin"]) for d in drawn]
    assert all(x["actions"] == x["least_actions"] for x in r["layouts"])


def test_always_engaging_fails_everywhere_and_names_the_worst_layouts(files, monkeypatch):
    play_with(monkeypatch, Engager)
    r = report(files, "--layouts", str(N))
    assert r["success_rate"] == 0.0 and r["optimal_rate"] == 0.0 and r["mean_action_ratio"] is None
    assert r["success_interval"] == [0.0, pytest.approx(Z95 ** 2 / (N + Z95 ** 2), abs=1e-4)]
    assert r["worst"] == list(range(5))
    rc, out, err = run_test(files, "--layouts", str(N))
    assert rc == 0, err
    first = r["layouts"][0]
    assert f"0/{N} succeed (0%, 95% interval 0-" in out
    assert f"worst: layout 0: object ({first['object'][0]:.4f}, {first['object'][1]:.4f})" in out


def test_all_is_the_check_sample(files, monkeypatch):
    from uarm_tui.sim.factory import make_env

    play_with(monkeypatch, Oracle)
    r = report(files, "--layouts")
    checks = make_env(scene_of(files[0])).layouts
    assert r["set"] == "all" and len(r["layouts"]) == 3 and r["success_rate"] == 1.0
    assert [tuple(x["object"]) for x in r["layouts"]] == [c["object"] for c in checks]


def test_same_seed_same_report_another_seed_other_layouts(files):
    a = run_test(files, "--layouts", "4", "--layout-seed", "7", "--noise", "0,2", "--json")
    assert a[0] == 0, a[2]
    assert run_test(files, "--layouts", "4", "--layout-seed", "7", "--noise", "0,2", "--json") == a
    other = report(files, "--layouts", "4", "--layout-seed", "8")
    assert [x["object"] for x in other["layouts"]] != [x["object"] for x in json.loads(a[1])["layouts"]]
    first = report(files, "--layouts", "2", "--layout-seed", "7")  # the first M of N are --layouts M's
    assert first["layouts"] == json.loads(a[1])["layouts"][:2]


# --- position noise --------------------------------------------------------------
def test_the_oracle_is_lost_as_soon_as_it_is_told_another_position(files, monkeypatch):
    """0 mm: every layout as without noise; 3 mm: no start observation is a layout's own."""
    play_with(monkeypatch, Oracle)
    r = report(files, "--layouts", str(N), "--noise", "0,3")
    assert [(x["mm"], x["successes"], x["success_rate"]) for x in r["noise"]] == [(0, N, 1.0), (3, 0, 0.0)]
    assert r["noise"][1]["success_interval"] == [0.0, pytest.approx(Z95 ** 2 / (N + Z95 ** 2), abs=1e-4)]
    rc, out, err = run_test(files, "--layouts", str(N), "--noise", "0,3")
    assert rc == 0, err
    assert f"  0 mm: {N}/{N} succeed (100%" in out and f"  3 mm: 0/{N} succeed (0%" in out


def sampled_run(files, n, seed, monkeypatch, policy):
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.learn.storage import load_table
    from uarm_tui.sim.factory import sampled_env

    play_with(monkeypatch, policy)
    loaded = load_table(files[1])
    env = sampled_env(scene_of(files[0]), n, seed)
    return TrainingRun(env, RunState(loaded.learn, loaded.seed, loaded.agent, loaded.values))


def test_no_noise_plays_every_layout_exactly_as_the_plain_run(files, monkeypatch):
    """Through reset(options={"object", "bin", "object_seen"}) at 0 mm the policy sees,
    step by step, what it sees from reset(options={"layout": k})."""
    from uarm_tui.commands.greedy_test_noise import noise_curve

    run = sampled_run(files, N, 3, monkeypatch, Hashed)
    plain = run.test_layouts()
    seen_plain = list(run.learner.seen)
    (zero,) = noise_curve(run, (0.0,), 3)
    assert run.learner.seen[N:] == seen_plain
    assert [(r.result.success, r.result.actions, r.result.reward) for r in zero.results] == [
        (r.result.success, r.result.actions, r.result.reward) for r in plain
    ]
    (off,) = noise_curve(run, (2.0,), 3)
    assert all(a[0] != b[0] for a, b in zip(run.learner.seen[2 * N:], seen_plain))  # each start is told otherwise


def test_the_told_position_is_where_the_noise_puts_it(files, monkeypatch):
    """Each episode's first observation is the one of the true layout told the object
    r mm away along the layout's drawn direction (computed here by hand)."""
    from uarm_tui.commands.greedy_test_noise import noise_angle, noise_curve

    run = sampled_run(files, N, 4, monkeypatch, Hashed)
    noise_curve(run, (4.0,), 4)
    env, checked = run.env, 0
    for k, o in enumerate(run.optima):
        a = noise_angle(4, k)
        told = (o.object[0] + 0.004 * math.cos(a), o.object[1] + 0.004 * math.sin(a))
        (x0, x1), (y0, y1) = _object_box(env.scene)
        if not (x0 <= told[0] <= x1 and y0 <= told[1] <= y1):
            continue  # clipped: test_told_positions_are_clipped_to_the_object_range
        obs, _ = env.reset(options={"object": o.object, "bin": o.bin, "object_seen": told})
        assert run.learner.seen[k][0] == obs.tobytes()
        checked += 1
    assert checked >= N // 2


def _object_box(scene):
    from uarm_tui.sim.uniform import uniform_ranges

    return uniform_ranges(scene)[0]


def test_told_positions_are_off_by_the_level_or_clipped_to_the_object_range():
    from uarm_tui.commands.greedy_test_noise import told_position

    box = ((-0.3, -0.2), (-0.1, -0.05))
    (x, y), clipped = told_position((-0.25, -0.08), 3.0, math.pi / 3, box)
    assert not clipped and math.hypot(x + 0.25, y + 0.08) == pytest.approx(0.003)
    assert (x, y) == pytest.approx((-0.25 + 0.0015, -0.08 + 0.003 * math.sqrt(3) / 2))
    assert told_position((-0.201, -0.08), 5.0, 0.0, box) == ((-0.2, pytest.approx(-0.08)), True)
    assert told_position((-0.25, -0.099), 5.0, -math.pi / 2, box) == ((pytest.approx(-0.25), -0.1), True)
    assert told_position((-0.25, -0.08), 0.0, 1.0, box) == ((-0.25, -0.08), False)
    assert told_position((-0.19, -0.08), 0.0, 1.0, box) == ((-0.19, -0.08), False)  # 0 mm: the truth, unclipped


def test_noise_directions_come_from_the_seed_and_the_layout():
    from uarm_tui.commands.greedy_test_noise import noise_angle

    assert noise_angle(1, 0) == noise_angle(1, 0)
    angles = {noise_angle(s, k) for s in (1, 2) for k in range(5)}
    assert len(angles) == 10 and all(0 <= a < 2 * math.pi for a in angles)


# --- refusals --------------------------------------------------------------------
@pytest.mark.parametrize("args, says", [
    (("--layouts", "0"), "a number of sampled layouts in [1, 10,000], got '0'"),
    (("--layouts", "10001"), "got '10001'"),
    (("--layouts", "many"), "must be all, training, held-out or a number"),
    (("--layouts", "3", "--layout-seed", "0"), "--layout-seed 0 is the scene's [scene.layout] split_seed"),
    (("--layouts", "3", "--layout-seed", "-1"), "--layout-seed"),
    (("--layouts", "held-out"), "a uniform scene has no held-out split"),
    (("--noise", "1"), "--noise needs --layouts N"),
    (("--layouts", "all", "--noise", "1"), "--noise needs --layouts N"),
    (("--layout-seed", "3"), "--layout-seed needs --layouts N"),
    (("--layouts", "3", "--noise", ",".join(map(str, range(21)))), "at most 20 levels"),
    (("--layouts", "3", "--noise", "1," * 5000), "at most 20 levels"),
    (("--layouts", "3", "--noise", "0,51"), "in [0, 50], got '51'"),
    (("--layouts", "3", "--noise", "-1"), "in [0, 50]"),
    (("--layouts", "3", "--noise", "nan"), "in [0, 50]"),
    (("--layouts", "3", "--noise", "1,2,1"), "level 1 mm is given twice"),
])
def test_bad_arguments_are_one_line_exit_2(files, args, says):
    rc, out, err = run_test(files, *args)
    assert rc == 2 and out == ""
    assert says in err and len(err.strip().splitlines()) <= 2 and "Traceback" not in err  # argparse: usage + error


def test_a_number_of_layouts_on_a_lattice_scene_is_refused():
    rc, out, err = cli("test", "--layouts", "5")  # the shipped table, the default scene
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "--layouts 5: sampled layouts need a uniform scene" in err


def test_noise_needs_a_uniform_object(tmp_path):
    config = tmp_path / "bin-only.toml"
    text = (ROOT / "scenes" / "anywhere.toml").read_text()
    config.write_text(text.replace('object = "uniform"', 'object = "fixed"').replace("checks = 60", "checks = 2"))
    rc, out, err = cli("train", "--agent", "linear-q", "--config", str(config), "--episodes", "1",
                       "--out-dir", str(tmp_path), "--name", "b", "--no-replays", "--quiet")
    assert rc == 0, err
    rc, out, err = cli("test", "--config", str(config), "--table", str(tmp_path / "b.npz"), "--layouts", "2", "--noise", "1")
    assert rc == 2 and 'needs [scene.layout] object = "uniform"' in err and len(err.strip().splitlines()) == 1


def test_the_parser_bound_is_the_simulator_bound():
    from uarm_tui.commands.greedy_test_layouts import MAX_SAMPLED
    from uarm_tui.sim.factory import MAX_SAMPLED_LAYOUTS

    assert MAX_SAMPLED == MAX_SAMPLED_LAYOUTS
