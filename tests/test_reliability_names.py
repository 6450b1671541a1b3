"""One writer per output name (issue 29): ``train`` locks ``NAME`` for its whole run,
the dashboard's saves take the same lock, a killed run's lock blocks nobody, and a
name whose files are an interrupted run's says how to resume it."""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.outputs import lock_name, plan_outputs
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.session_history import SessionHistory
from uarm_tui.learn.storage import load_table, make_manifest, save_table
from uarm_tui.locks import lock_path
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import space_sizes
from cli_helpers import cli
from test_reliability_interrupts import LONG, Proc, assert_consistent, temporaries

pytestmark = pytest.mark.skipif(os.name != "posix", reason="flock and POSIX signals")

QUICK = ["--episodes", "3", "--no-replays", "--out-dir", "out"]


@pytest.fixture
def procs():
    """The ``Proc`` subprocesses a test starts, killed if it fails before they end."""
    started: list[Proc] = []
    yield started
    for proc in started:
        if proc.p.poll() is None:
            proc.p.kill()
            proc.p.communicate()


def one_line(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_a_second_writer_of_a_live_run_s_name_is_refused_and_the_live_run_keeps_its_files(work, procs):
    out = work / "out"
    live = Proc(work, "train", "--no-replays", "--quiet", "--out-dir", "out", *LONG, UARM_TUI_PAUSE_AT_EPISODE="5")
    procs.append(live)
    live.wait_marker()  # training seed0, its CSV and log streaming to temporary files
    streaming = temporaries(out)
    assert streaming
    for extra in (["--name", "seed0"], ["--force"], ["--name", "seed0", "--force"]):
        rc, stdout, err = cli("train", *QUICK, *extra)
        assert rc == 2 and stdout == "", err
        line = one_line(err)
        assert "out/seed0.npz: another run is writing it" in line and f"pid {live.p.pid}, uarm-tui train" in line
        assert "leftover" not in line
    # a default name moves on, saying why
    rc, _, err = cli("train", *QUICK)
    assert rc == 0, err
    assert f"out/seed0.npz is being written by another run (pid {live.p.pid}" in err and "this run writes out/seed0-2.npz" in err
    assert "leftover" not in err
    assert all(p.exists() for p in streaming)  # nobody touched the live run's files
    live.signal(signal.SIGINT)
    rc, _, err = live.finish()
    assert rc == 130, err
    assert_consistent(out, "seed0", 5)
    assert load_table(out / "seed0-2.npz").progress["episodes"] == 3
    assert not lock_path(out, "seed0").exists() and not lock_path(out, "seed0-2").exists()


def test_an_interrupted_run_s_name_says_how_to_resume_it_and_that_command_resumes(work, procs):
    out = work / "out"
    cut = Proc(work, "train", "--name", "cut", "--no-replays", "--quiet", "--out-dir", "out", *LONG,
               UARM_TUI_PAUSE_AT_EPISODE="4")
    procs.append(cut)
    cut.wait_marker()
    cut.signal(signal.SIGINT)
    assert cut.finish()[0] == 130
    rc, _, err = cli("train", *QUICK, "--name", "cut")  # the same command again
    assert rc == 2
    line = one_line(err)
    assert line.startswith("uarm-tui: error: out/cut.npz: holds a run interrupted after episode 4: resume it with ")
    assert "pass --force to overwrite" not in line and "--force without --table discards it" in line
    command = line.split("resume it with ", 1)[1].split(" (", 1)[0]
    assert command == "uarm-tui train --table out/cut.npz --force"
    rc, stdout, err = cli(*shlex.split(command)[1:], "--episodes", "2", "--no-replays", "--json")
    assert rc == 0, err
    assert json.loads(stdout)["total_episodes"] == 6  # continued, not started over
    assert_consistent(out, "cut", 6)
    # a default name passes an interrupted run by, and says how to resume it
    cut = Proc(work, "train", "--no-replays", "--quiet", "--out-dir", "out", *LONG, UARM_TUI_PAUSE_AT_EPISODE="3")
    procs.append(cut)
    cut.wait_marker()
    cut.signal(signal.SIGINT)
    assert cut.finish()[0] == 130
    rc, _, err = cli("train", *QUICK)
    assert rc == 0, err
    assert ("out/seed0.npz holds a run interrupted after episode 3 (kept; resume it with "
            "uarm-tui train --table out/seed0.npz --force); this run writes out/seed0-2.npz") in err


def _table(path: Path, stop_reason: str | None, episodes: int = 7) -> None:
    progress = {"episodes": episodes, "successes": 0, "steps": 3 * episodes, "first_success": None, "first_optimal": None}
    save_table(path, QTable(*space_sizes(SceneConfig())),
               make_manifest(SceneConfig(), LearnConfig(), 0, "qlearning", progress, stop_reason))


def test_only_an_interrupted_table_is_offered_for_resuming(tmp_path):
    _table(tmp_path / "cut.npz", "interrupted")
    _table(tmp_path / "done.npz", "stopping_rule")
    with pytest.raises(UarmError) as refused:
        plan_outputs(tmp_path, "cut", chosen=True, force=False)
    assert f"interrupted after episode 7: resume it with uarm-tui train --table {tmp_path}/cut.npz --force" in str(refused.value)
    with pytest.raises(UarmError, match=r"done.npz: already exists \(pass --force to overwrite it"):
        plan_outputs(tmp_path, "done", chosen=True, force=False)
    forced = plan_outputs(tmp_path, "cut", chosen=True, force=True)  # --force: discarding it is still possible
    assert forced.table == tmp_path / "cut.npz"
    forced.release()


def test_the_lock_of_a_killed_run_blocks_nothing(tmp_path):
    """flock: the kernel drops the lock when its holder dies, even by SIGKILL."""
    script = (
        "import os, signal, sys\n"
        "from pathlib import Path\n"
        "from uarm_tui.learn.outputs import lock_name\n"
        "lock = lock_name(Path(sys.argv[1]), 'run', 'uarm-tui train')\n"
        "assert lock is not None\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    done = subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == -signal.SIGKILL, done.stderr
    assert "uarm-tui train" in lock_path(tmp_path, "run").read_text()  # its lock file stays ...
    paths = plan_outputs(tmp_path, "run", chosen=True, force=False)  # ... and is taken over
    assert paths.table == tmp_path / "run.npz" and str(os.getpid()) in lock_path(tmp_path, "run").read_text()
    paths.release()
    assert not lock_path(tmp_path, "run").exists()


def _session_save(directory: Path, stem: str) -> Path:
    values = QTable(*space_sizes(SceneConfig()))
    progress = {"episodes": 0, "successes": 0, "steps": 0, "first_success": None, "first_optimal": None}
    history = SessionHistory()
    try:
        return history.save_new(directory, stem, values, make_manifest(SceneConfig(), LearnConfig(), 0, "qlearning", progress, None), 0)
    finally:
        history.close()


def test_a_dashboard_save_passes_by_a_name_a_run_is_writing(tmp_path):
    run = plan_outputs(tmp_path, "dashboard-seed0-ep00000", chosen=True, force=False)  # a train run, just started
    try:
        saved = _session_save(tmp_path, "dashboard-seed0-ep00000")
    finally:
        run.release()
    assert saved == tmp_path / "dashboard-seed0-ep00000-2.npz"
    assert load_table(saved).progress["episodes"] == 0


def test_a_run_cannot_take_a_name_while_the_dashboard_saves_it(tmp_path, monkeypatch):
    import uarm_tui.learn.session_history as session_history

    seen = []
    prepare = session_history.prepare_table

    def train_meanwhile(path, values, manifest):  # a `train --name ... --force` in the middle of the save
        with pytest.raises(UarmError) as refused:
            plan_outputs(tmp_path, path.stem, chosen=True, force=True)
        seen.append(str(refused.value))
        return prepare(path, values, manifest)

    monkeypatch.setattr(session_history, "prepare_table", train_meanwhile)
    saved = _session_save(tmp_path, "dash")
    assert saved == tmp_path / "dash.npz" and len(seen) == 1
    assert "another run is writing it" in seen[0] and f"pid {os.getpid()}, the uarm-tui dashboard" in seen[0]
    again = lock_name(tmp_path, "dash", "uarm-tui train")
    assert again is not None  # released once saved
    again.release()


def test_a_lock_file_planted_as_a_link_is_refused_and_its_target_untouched(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep")
    lock_path(tmp_path, "run").symlink_to(target)
    with pytest.raises(UarmError, match="cannot create the lock file") as refused:
        plan_outputs(tmp_path, "run", chosen=True, force=False)
    assert str(lock_path(tmp_path, "run")) in str(refused.value) and "\n" not in str(refused.value)
    assert target.read_text() == "keep"
