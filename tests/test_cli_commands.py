"""train / test / solve end to end: JSON output, human output, files, replays,
Ctrl-C, and that headless commands never import textual."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uarm_tui.atomic import is_temporary
from cli_helpers import run_cli
from uarm_tui.cli import main
from uarm_tui.learn.storage import load_table

TRAIN_KEYS = {
    "episodes", "successes", "stopped_by_rule", "stop_reason", "wall_time", "table", "csv", "log",
    "test", "first_success", "first_optimal", "optimum", "total_episodes", "replays",
}  # fmt: skip
TEST_KEYS = {"success", "steps", "reward", "explorations"}


def test_train_json_is_one_object_with_the_keys(capsys, work):
    rc, out, err = run_cli(capsys, "train", "--episodes", "40", "--no-replays", "--json")
    assert rc == 0 and err == ""
    res = json.loads(out)  # exactly one JSON document on stdout
    assert TRAIN_KEYS <= set(res)
    assert TEST_KEYS <= set(res["test"])
    assert set(res["optimum"]) == {"least_actions", "best_return"}
    assert res["episodes"] == 40 and res["stop_reason"] == "episode_budget" and res["stopped_by_rule"] is False
    for key in ("table", "csv", "log"):
        assert Path(res[key]).is_file() and Path(res[key]).parent == Path("saved_tables")
    assert not [p for p in Path("saved_tables").iterdir() if is_temporary(p)]


def test_train_human_output_has_summary_and_test(capsys, work):
    rc, out, err = run_cli(capsys, "train", "--episodes", "30", "--no-replays", "--name", "h")
    assert rc == 0
    for words in ("episodes", "stopped by", "--episodes budget", "wall time", "saved_tables/h.npz",
                  "h.episodes.csv", "h.log", "greedy test:"):
        assert words in out
    assert err == ""  # no progress bar when stderr is not a terminal


def test_quiet_prints_one_line(capsys, work):
    rc, out, _ = run_cli(capsys, "train", "--episodes", "10", "--no-replays", "--quiet")
    assert rc == 0 and len(out.strip().splitlines()) == 1 and "greedy test" in out


def test_test_command_default_table_is_the_packaged_one(capsys, work):
    rc, out, _ = run_cli(capsys, "test", "--json")
    assert rc == 0
    res = json.loads(out)
    assert TEST_KEYS <= set(res)
    assert Path(res["table"]).resolve() == (Path(__file__).parents[1] / "uarm_tui" / "data" / "default.npz").resolve()
    assert res["success"] is True and res["steps"] == 5 and res["reward"] == 12.0 and res["explorations"] == 0


def test_test_command_prefers_saved_tables_default(capsys, work):
    run_cli(capsys, "train", "--episodes", "15", "--no-replays", "--name", "default")
    rc, out, _ = run_cli(capsys, "test", "--json")
    assert json.loads(out)["table"] == str(Path("saved_tables") / "default.npz")
    assert json.loads(out)["trained_episodes"] == 15


def test_test_command_human_fields(capsys, work):
    rc, out, _ = run_cli(capsys, "test")
    assert rc == 0
    for words in ("success", "yes", "total steps", "5", "exploratory steps", "total reward", "+12"):
        assert words in out


def test_test_with_exploration_is_seeded(capsys, work):
    runs = [json.loads(run_cli(capsys, "test", "--episodes", "30", "--epsilon", "0.2", "--seed", s, "--json")[1])
            for s in ("1", "1", "2")]
    assert runs[0] == runs[1] and runs[0]["results"] != runs[2]["results"]
    assert any(r["explorations"] for r in runs[0]["results"])


def test_solve_prints_the_optimum(capsys, work):
    rc, out, _ = run_cli(capsys, "solve")
    lines = out.splitlines()
    assert rc == 0 and lines[0].startswith("  1.") and "total: 5 actions, return +12" in out
    assert sum(1 for line in lines if line.strip()[:2].rstrip(".").isdigit()) == 5
    res = json.loads(run_cli(capsys, "solve", "--json")[1])
    assert res["least_actions"] == len(res["actions"]) == 5
    assert sum(a["reward"] for a in res["actions"]) == res["shortest_return"] == 12.0


def test_debug_log_has_every_q_update(capsys, work):
    run_cli(capsys, "train", "--episodes", "20", "--no-replays", "--log-level", "debug", "--name", "d")
    run_cli(capsys, "train", "--episodes", "20", "--no-replays", "--name", "i")
    debug = Path("saved_tables/d.log").read_text()
    steps = load_table("saved_tables/d.npz").manifest["progress"]["steps"]
    assert debug.count("DEBUG update Q[") == steps
    assert "DEBUG" not in Path("saved_tables/i.log").read_text()
    assert Path("saved_tables/d.episodes.csv").read_bytes() == Path("saved_tables/i.episodes.csv").read_bytes()


def test_replays_are_recorded_during_train_and_test(capsys, work):
    format_ = pytest.importorskip("uarm_tui.replay.format")
    rc, out, err = run_cli(capsys, "train", "--seed", "2", "--record-every", "500", "--json")
    assert rc == 0, err
    res = json.loads(out)
    names = sorted(Path(p).name for p in res["replays"])
    assert any(n.endswith("-first-success.jsonl") for n in names)
    assert any(n.endswith("-first-optimal.jsonl") for n in names)
    assert any(n.endswith("-test.jsonl") for n in names)
    assert sum(n.endswith("-every.jsonl") for n in names) == res["total_episodes"] // 500
    first = format_.load_replay(next(Path(p) for p in res["replays"] if p.endswith("-first-success.jsonl")))
    assert first.header["episode"] == res["first_success"] and first.header["outcome"]["success"]
    rc, out, err = run_cli(capsys, "test", "--table", res["table"], "--record", "--json")
    replay = format_.load_replay(json.loads(out)["replay"])
    assert replay.header["greedy"] and len(replay.steps) == 5
    assert Path(json.loads(out)["replay"]) == Path("replays") / "seed2-test.jsonl"


def test_force_replaces_outputs_atomically(capsys, work):
    run_cli(capsys, "train", "--episodes", "10", "--no-replays")
    rc, out, _ = run_cli(capsys, "train", "--episodes", "12", "--no-replays", "--force", "--json")
    assert rc == 0
    assert load_table("saved_tables/seed0.npz").manifest["progress"]["episodes"] == 12
    assert len(Path("saved_tables/seed0.episodes.csv").read_text().splitlines()) == 13


def _subprocess(code: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_headless_commands_do_not_import_textual(tmp_path):
    code = (
        "import sys\n"
        "from uarm_tui.cli import main\n"
        "args = sys.argv[1:]\n"
        "for argv in ([ 'solve', '--json'], ['test', '--json'],\n"
        "             ['train', '--episodes', '5', '--no-replays', '--json', '--out-dir', 'o']):\n"
        "    assert main(argv) == 0\n"
        "try:\n"
        "    main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "bad = sorted(m for m in sys.modules if m == 'textual' or m.startswith('textual.'))\n"
        "print('TEXTUAL', bad)\n"
    )
    p = _subprocess(code, tmp_path)
    assert p.returncode == 0, p.stderr
    assert "TEXTUAL []" in p.stdout


def test_python_dash_m_runs_test_and_solve(tmp_path):
    for args in (["test", "--json"], ["solve", "--json"]):
        p = subprocess.run([sys.executable, "-m", "uarm_tui", *args], cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        assert json.loads(p.stdout)["command"] == args[0]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_stops_after_the_episode_and_saves_a_consistent_table(tmp_path, signum):
    """SIGINT (or SIGTERM, as ``kill`` sends) once training is under way: exit 130, and the table, CSV and log agree."""
    cmd = [sys.executable, "-m", "uarm_tui", "train", "--no-replays", "--min-episodes", "1000000",
           "--max-episodes", "1000000", "--json", "--out-dir", "out"]
    (tmp_path / "out").mkdir()
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not any(is_temporary(p) for p in (tmp_path / "out").iterdir()):  # episodes are being streamed
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.02)
    time.sleep(0.3)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    res = json.loads(out)
    assert res["stop_reason"] == "interrupted"
    loaded = load_table(tmp_path / "out" / "seed0.npz")
    n = loaded.manifest["progress"]["episodes"]
    assert n == res["total_episodes"] > 0
    rows = (tmp_path / "out" / "seed0.episodes.csv").read_text().splitlines()
    assert len(rows) == n + 1 and rows[-1].startswith(f"{n},")
    assert not [p for p in (tmp_path / "out").iterdir() if is_temporary(p)]


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
def test_ctrl_c_resume_matches_uninterrupted(tmp_path, capsys, monkeypatch):
    """A run stopped by Ctrl-C resumes to the same table as a run never stopped."""
    monkeypatch.chdir(tmp_path)
    calls = {"n": 0}
    import uarm_tui.learn.run as trainer_mod

    original = trainer_mod.TrainingRun.train_episode

    def run_one(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 250:
            os.kill(os.getpid(), signal.SIGINT)  # handled between episodes by train's latch
        return original(self, *a, **k)

    monkeypatch.setattr(trainer_mod.TrainingRun, "train_episode", run_one)
    rc, out, _ = run_cli(capsys, "train", "--seed", "4", "--episodes", "600", "--no-replays", "--json", "--name", "cut")
    assert rc == 130 and json.loads(out)["total_episodes"] == 250
    monkeypatch.setattr(trainer_mod.TrainingRun, "train_episode", original)
    rc, out, _ = run_cli(capsys, "train", "--table", "saved_tables/cut.npz", "--episodes", "350", "--no-replays", "--json", "--name", "cut2")
    run_cli(capsys, "train", "--seed", "4", "--episodes", "600", "--no-replays", "--json", "--name", "whole")
    assert load_table("saved_tables/cut2.npz").values == load_table("saved_tables/whole.npz").values
    assert Path("saved_tables/cut2.episodes.csv").read_bytes() == Path("saved_tables/whole.episodes.csv").read_bytes()
