"""Ctrl-C and SIGKILL against real ``python -m uarm_tui`` processes.

The processes are stopped at known points with the test-only pause points:
``UARM_TUI_PAUSE_AT_EPISODE`` (train waits after that episode) and
``UARM_TUI_PAUSE_IN_SAVE`` (a save waits half-way through writing a file whose
name ends with the given suffix, or just before its rename with ``commit:``).
Each pause writes ``UARM_TUI_PAUSE_MARKER`` so the test knows when to strike.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.atomic import is_temporary
from uarm_tui.errors import UarmError
from uarm_tui.learn.storage import load_table
from uarm_tui.locks import is_lock_file
from uarm_tui.replay.format import load_replay
from uarm_tui.replay.listing import list_replays, scan_replays
from uarm_tui.ui.models.table_files import table_files
from cli_helpers import cli

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")

LONG = ["--min-episodes", "100000000", "--max-episodes", "100000000"]  # only a signal or --episodes ends it
TIMEOUT = 60  # seconds: a liveness bound, never a speed assertion




class Proc:
    """A ``python -m uarm_tui`` subprocess with pause points and a marker file."""

    def __init__(self, cwd: Path, *args: str, script: str | None = None, **env: str) -> None:
        self.marker = cwd / f".marker-{time.monotonic_ns()}"
        full_env = dict(os.environ, UARM_TUI_PAUSE_MARKER=str(self.marker), **env)
        full_env.setdefault("UARM_TUI_PAUSE_SECONDS", "60")
        command = [sys.executable, "-c", script, *args] if script else [sys.executable, "-m", "uarm_tui", *args]
        self.p = subprocess.Popen(
            command, cwd=cwd, env=full_env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )

    def wait_marker(self, previous: str | None = None) -> str:
        """Wait until the process is paused (the marker exists, with new content)."""
        deadline = time.monotonic() + TIMEOUT
        while True:
            if self.marker.exists():
                text = self.marker.read_text()
                if text and text != previous:
                    return text
            if self.p.poll() is not None:
                out, err = self.p.communicate()
                raise AssertionError(f"exited ({self.p.returncode}) before pausing: {err}")
            assert time.monotonic() < deadline, "never paused"
            time.sleep(0.01)

    def signal(self, sig: int) -> None:
        self.p.send_signal(sig)

    def finish(self) -> tuple[int, str, str]:
        out, err = self.p.communicate(timeout=TIMEOUT)
        self.marker.unlink(missing_ok=True)
        return self.p.returncode, out, err


def snapshot(d: Path) -> dict[str, bytes]:
    """The files of ``d``, leaving out temporary files and the lock a killed run leaves (``.NAME.lock``)."""
    return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file() and not is_temporary(p) and not is_lock_file(p)}


def temporaries(d: Path) -> list[Path]:
    return [p for p in d.iterdir() if is_temporary(p)]


def csv_rows(path: Path) -> list[str]:
    return path.read_text().splitlines()[1:]


def assert_consistent(out: Path, name: str, episodes: int, clean: bool = True) -> None:
    """Table, CSV and log of one run describe the same episodes; the CSV is the one the manifest names."""
    loaded = load_table(out / f"{name}.npz")
    assert loaded.manifest["progress"]["episodes"] == episodes
    csv = out / f"{name}.episodes.csv"
    rows = csv_rows(csv)
    assert [int(r.split(",")[0]) for r in rows] == list(range(1, episodes + 1))
    assert loaded.csv_sha256 == hashlib.sha256(csv.read_bytes()).hexdigest()
    log = (out / f"{name}.log").read_text()
    assert f"stopped after episode {episodes}:" in log.splitlines()[-2]
    if clean:
        assert not temporaries(out)


def arrays(path: Path) -> tuple[np.ndarray, np.ndarray]:
    a = load_table(path).values.to_arrays()
    return a["states"], a["values"]


# --- Ctrl-C -----------------------------------------------------------------------------
def test_ctrl_c_saves_consistent_files_says_where_and_resumes_to_the_uninterrupted_result(work):
    out = work / "out"
    proc = Proc(work, "train", "--seed", "4", "--no-replays", "--quiet", "--out-dir", "out", "--name", "cut",
                "--episodes", "600", *LONG, UARM_TUI_PAUSE_AT_EPISODE="250")
    proc.wait_marker()
    proc.signal(signal.SIGINT)
    rc, stdout, err = proc.finish()
    assert rc == 130, err
    assert "250 episodes (interrupted)" in stdout
    notice = [line for line in err.splitlines() if "interrupted after episode 250" in line]
    assert len(notice) == 1, err
    for f in ("out/cut.npz", "out/cut.episodes.csv", "out/cut.log", "--table out/cut.npz"):
        assert f in notice[0]
    assert "Traceback" not in err
    assert_consistent(out, "cut", 250)
    assert load_table(out / "cut.npz").manifest["stop_reason"] == "interrupted"

    # resume in place, then compare with a run that was never interrupted
    rc, _, err = cli("train", "--table", "out/cut.npz", "--force", "--episodes", "350", "--no-replays", "--json", "--out-dir", "out")
    assert rc == 0, err
    rc, _, err = cli("train", "--seed", "4", "--episodes", "600", *LONG, "--no-replays", "--json", "--out-dir", "out", "--name", "whole")
    assert rc == 0, err
    assert_consistent(out, "cut", 600)
    for a, b in zip(arrays(out / "cut.npz"), arrays(out / "whole.npz")):
        assert np.array_equal(a, b)
    assert (out / "cut.episodes.csv").read_bytes() == (out / "whole.episodes.csv").read_bytes()


def test_second_ctrl_c_quits_at_once_during_a_save_and_leaves_the_old_files(work):
    out = work / "out"
    assert cli("train", "--episodes", "50", "--no-replays", "--json", "--out-dir", "out")[0] == 0
    before = snapshot(out)
    proc = Proc(work, "train", "--force", "--no-replays", "--json", "--out-dir", "out", *LONG,
                UARM_TUI_PAUSE_AT_EPISODE="200", UARM_TUI_PAUSE_IN_SAVE=".npz")
    first = proc.wait_marker()
    proc.signal(signal.SIGINT)  # stop after episode 200 and save ...
    target = proc.wait_marker(previous=first)  # ... the table save is now half-written and paused (60 s)
    assert target.endswith("seed0.npz")
    assert temporaries(out), "the save should be under way"
    proc.signal(signal.SIGINT)  # quit at once: well before the pause would end
    rc, stdout, err = proc.finish()
    assert rc == 130
    assert stdout == ""
    assert err.strip().splitlines()[-1] == "uarm-tui: interrupted"
    assert "Traceback" not in err
    assert snapshot(out) == before  # nothing replaced, nothing half-written under a real name
    assert not temporaries(out)  # and the temporary files are gone


def test_second_ctrl_c_during_the_commit_renames_waits_for_them(work):
    """The only place a second Ctrl-C is held back: the renames that make the CSV,
    the log and the table appear together. It quits right after them."""
    out = work / "out"
    proc = Proc(work, "train", "--no-replays", "--json", "--out-dir", "out", *LONG,
                UARM_TUI_PAUSE_AT_EPISODE="120", UARM_TUI_PAUSE_IN_SAVE="commit:.npz", UARM_TUI_PAUSE_SECONDS="1")
    first = proc.wait_marker()
    proc.signal(signal.SIGINT)
    proc.wait_marker(previous=first)  # the CSV and the log are renamed, the table is about to be
    proc.signal(signal.SIGINT)
    rc, stdout, err = proc.finish()
    assert rc == 130
    assert "interrupted after episode 120" in err and err.strip().endswith("uarm-tui: interrupted")
    assert_consistent(out, "seed0", 120)


def test_second_ctrl_c_of_a_json_sweep_still_prints_its_one_object(work):
    """Before, ``sweep --json`` printed nothing after a second Ctrl-C; it prints the
    object it prints after one, ``interrupted: true``, counting the recorded runs."""
    (work / "one.toml").write_text('[sweep]\nseeds = "0"\nepisodes = 3\n')
    (work / "three.toml").write_text('[sweep]\nseeds = "0-2"\nepisodes = 3\n')
    rc, _, err = cli("sweep", "one.toml", "--out", "out", "--workers", "1", "--json")  # seed 0 is recorded
    assert rc == 0, err
    proc = Proc(work, "sweep", "three.toml", "--out", "out", "--workers", "1", "--json", UARM_TUI_PAUSE_AT_EPISODE="1")
    proc.wait_marker()  # in seed 1's run
    proc.signal(signal.SIGINT)  # no new run ...
    time.sleep(0.5)  # (two signals at once would be one)
    proc.signal(signal.SIGINT)  # ... and the running one cancelled
    rc, stdout, err = proc.finish()
    assert rc == 130, err
    summary = json.loads(stdout)  # one object, and nothing else on stdout
    assert summary["interrupted"] is True and summary["command"] == "sweep"
    assert (summary["runs"], summary["already_done"], summary["done"], summary["remaining"]) == (3, 1, 0, 2)
    assert "interrupted again" in err and "Traceback" not in err
    assert len(csv_rows(work / "out" / "results.csv")) == 1  # seed 0's row stays; seed 1's run is redone next time


@pytest.mark.parametrize("command", [["train", "--no-replays"], ["--help"]])
def test_ctrl_c_while_the_command_line_starts_is_one_line_and_130(work, command):
    """The first tenth of a second (the parser being built, before any command's own
    Ctrl-C handling): one line, exit status 130, no traceback."""
    proc = Proc(work, *command, UARM_TUI_PAUSE_AT_START="1")
    assert proc.wait_marker() == "start"
    proc.signal(signal.SIGINT)
    rc, stdout, err = proc.finish()
    assert (rc, stdout, err) == (130, "", "uarm-tui: interrupted\n")


# --- SIGKILL in the middle of a save ------------------------------------------------------
@pytest.fixture(scope="module")
def previous_run_made(tmp_path_factory):
    """The finished run of ``previous_run``, trained once for the module (1,500 episodes), in a
    directory of its own, with the same relative paths as in a test's working directory."""
    made = tmp_path_factory.mktemp("previous-run")
    (made / "out").mkdir()
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(made)
        patch.setenv("COLUMNS", "0")  # as no_columns (function-scoped) leaves it for a test
        patch.delenv("COLUMNS")
        rc, _, err = cli("train", "--episodes", "1500", "--json", "--out-dir", "out", "--replays-dir", "replays")
    assert rc == 0, err
    return made


@pytest.fixture
def previous_run(work, previous_run_made):
    """A finished run (table, CSV, log, replays) that a killed run must not damage: a copy,
    byte for byte, of the module's (none of its files names the directory it is in)."""
    for name in ("out", "replays"):
        shutil.copytree(previous_run_made / name, work / name, dirs_exist_ok=True)
    return snapshot(work / "out"), snapshot(work / "replays")


def _killed_mid_save(work: Path, suffix: str, *args: str) -> str:
    proc = Proc(work, "train", "--force", "--json", "--out-dir", "out", "--replays-dir", "replays", *args,
                UARM_TUI_PAUSE_IN_SAVE=suffix)
    target = proc.wait_marker()
    proc.signal(signal.SIGKILL)
    proc.finish()
    return target


@pytest.mark.parametrize("suffix", [".npz", ".episodes.csv", ".log"])
def test_sigkill_during_a_save_keeps_the_previous_files(work, previous_run, suffix):
    out = work / "out"
    tables, replays = previous_run
    target = _killed_mid_save(work, suffix, "--episodes", "1400", "--no-replays")
    assert target.endswith(f"seed0{suffix}")
    assert snapshot(out) == tables and snapshot(work / "replays") == replays
    leftovers = temporaries(out)
    assert leftovers, "the killed save leaves its temporary file, which nothing may take for a table"
    assert_consistent(out, "seed0", 1500, clean=False)
    assert table_files(out) == [out / "seed0.npz"]  # the dashboard's table list
    for tmp in leftovers:
        if ".npz" in tmp.name:
            with pytest.raises(UarmError, match="temporary file"):
                load_table(tmp)
    assert (out / ".seed0.lock").is_file()  # the killed run's lock file stays, but the kernel dropped its lock
    # and training resumes from the intact table: the dead run's lock blocks nothing
    rc, res, err = cli("train", "--table", "out/seed0.npz", "--force", "--episodes", "10", "--no-replays", "--json", "--out-dir", "out")
    assert rc == 0, err
    assert json.loads(res)["total_episodes"] == 1510
    assert "leftover" in err and all(p.name in err for p in leftovers)  # pointed out, never deleted
    assert all(p.exists() for p in leftovers)
    assert not (out / ".seed0.lock").exists()  # a run that ends removes its lock file


def test_sigkill_while_the_csv_streams_keeps_the_previous_files(work, previous_run):
    out = work / "out"
    proc = Proc(work, "train", "--force", "--no-replays", "--json", "--out-dir", "out", *LONG)
    deadline = time.monotonic() + TIMEOUT
    while not any(t.stat().st_size > 0 for t in temporaries(out) if "episodes.csv" in t.name):
        assert proc.p.poll() is None and time.monotonic() < deadline
        time.sleep(0.01)
    proc.signal(signal.SIGKILL)
    proc.finish()
    assert snapshot(out) == previous_run[0]
    assert_consistent(out, "seed0", 1500, clean=False)


def test_sigkill_between_the_csv_and_the_table_commit_resumes_cleanly(work, previous_run):
    """Killed after the CSV and log were renamed but before the table was: the CSV is
    ahead of its table. A resume trims it and ends exactly like an uninterrupted run."""
    out = work / "out"
    _killed_mid_save(work, "commit:.npz", "--table", "out/seed0.npz", "--episodes", "100", "--no-replays")
    assert load_table(out / "seed0.npz").manifest["progress"]["episodes"] == 1500  # the old table
    assert len(csv_rows(out / "seed0.episodes.csv")) == 1600  # the new CSV, ahead of it
    rc, _, err = cli("train", "--table", "out/seed0.npz", "--force", "--episodes", "100", "--no-replays", "--json", "--out-dir", "out")
    assert rc == 0, err
    assert_consistent(out, "seed0", 1600, clean=False)  # (the killed rename's complete temporary file remains)
    rc, _, err = cli("train", "--episodes", "1600", "--no-replays", "--json", "--out-dir", "out", "--name", "whole")
    assert rc == 0, err
    for a, b in zip(arrays(out / "seed0.npz"), arrays(out / "whole.npz")):
        assert np.array_equal(a, b)
    assert (out / "seed0.episodes.csv").read_bytes() == (out / "whole.episodes.csv").read_bytes()


def test_a_csv_left_by_another_run_is_not_taken_for_the_tables(work, previous_run):
    """A --force run with other settings killed in the same place leaves the old table
    next to a CSV of different episodes; the manifest's digest of the CSV catches it."""
    out = work / "out"
    _killed_mid_save(work, "commit:.npz", "--episodes", "1600", "--epsilon", "0.5", "--no-replays")
    assert load_table(out / "seed0.npz").manifest["progress"]["episodes"] == 1500
    rc, _, err = cli("train", "--table", "out/seed0.npz", "--force", "--episodes", "5", "--no-replays", "--out-dir", "out")
    assert rc == 2
    assert "seed0.episodes.csv" in err and "not the ones its table was trained with" in err
    assert len(err.strip().splitlines()) == 1


def test_sigkill_during_a_replay_save_lists_only_complete_replays(work, previous_run):
    replays = work / "replays"
    before = snapshot(replays)
    target = _killed_mid_save(work, ".jsonl", "--episodes", "1500", "--replays-dir", "replays2")
    assert "first-success" in target
    leftovers = temporaries(work / "replays2")
    assert leftovers and not [p for p in (work / "replays2").iterdir() if not is_temporary(p)]
    assert list_replays(work / "replays2") == [] and scan_replays(work / "replays2") == []
    rc, stdout, err = cli("replay", "--list", "replays2")
    assert rc == 0 and "no replays" in stdout and "invalid" not in stdout
    assert snapshot(replays) == before


def test_sigkill_during_test_record_force_keeps_the_old_replay(work, previous_run):
    replays = work / "replays"
    old = sorted(p for p in replays.iterdir() if p.name.endswith("-test.jsonl"))[0]
    data = old.read_bytes()
    proc = Proc(work, "test", "--table", "out/seed0.npz", "--record", str(old), "--force", "--json",
                UARM_TUI_PAUSE_IN_SAVE=".jsonl")
    proc.wait_marker()
    proc.signal(signal.SIGKILL)
    proc.finish()
    assert old.read_bytes() == data
    load_replay(old)
    assert [h["tag"] for _, h in list_replays(replays)].count("test") == 1


# --- the dashboard ----------------------------------------------------------------------------
DASHBOARD = """
import asyncio, sys
from pathlib import Path
from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext

async def main(d):
    ctx = DashboardContext(SceneConfig(), LearnConfig(min_episodes=10**8, max_episodes=10**8), 0,
                           table_dir=Path(d), replay_dir=Path(d) / "replays")
    app = UarmApp(ctx)
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.press("space")  # train at full speed, until there is learning to save
        while getattr(getattr(app.screen, "session", None), "progress", None) is None or app.screen.session.progress.episodes < 20:
            await pilot.pause(0.02)
        await pilot.press("s")  # save: the save pauses half-written (UARM_TUI_PAUSE_IN_SAVE)
        await asyncio.sleep(120)

asyncio.run(main(sys.argv[1]))
"""


def test_sigkill_while_the_dashboard_saves_leaves_no_table_that_looks_valid(work):
    tables = work / "tables"
    tables.mkdir()
    old = tables / "old.npz"
    old.write_bytes((Path(__file__).resolve().parents[1] / "saved_tables" / "default.npz").read_bytes())
    data = old.read_bytes()
    proc = Proc(work, str(tables), script=DASHBOARD, UARM_TUI_PAUSE_IN_SAVE=".npz")
    assert "dashboard-seed0-ep" in proc.wait_marker()  # the dashboard's own save, half-written
    proc.signal(signal.SIGKILL)
    proc.finish()
    assert old.read_bytes() == data
    load_table(old)
    assert table_files(tables) == [old]  # the dashboard's own list: only complete tables
    leftovers = temporaries(tables)
    assert leftovers and all(is_temporary(p) for p in leftovers)
    for p in leftovers:
        with pytest.raises(UarmError):
            load_table(p)
