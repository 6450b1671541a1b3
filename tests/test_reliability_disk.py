"""Read-only directories and full disks: one line, exit status 2, nothing saved is lost.

Two ways, because tests often run as root (which ignores permission bits):

* in-process, always: every save goes through ``uarm_tui.atomic._mkstemp`` and
  ``_fdopen``; a fake disk stands in for them and refuses to create files
  (EROFS, EACCES) or runs out of space after N bytes (ENOSPC), wherever that
  falls: the CSV header, the stream of rows, the log, the table, a replay;
* for real, when possible: a tmpfs mounted read-only or filled up (needs
  ``mount``, i.e. root with CAP_SYS_ADMIN), or ``chmod 0555`` when not root.
  Otherwise those tests are skipped and say why.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from uarm_tui import atomic
from uarm_tui.atomic import is_temporary
from uarm_tui.errors import UarmError
from uarm_tui.learn.storage import load_table, save_table
from uarm_tui.replay.format import load_replay
from cli_helpers import cli

TRAIN = ["train", "--out-dir", "out", "--replays-dir", "replays", "--json"]
# the in-process runs share one model per scene (conftest.py): what is checked is where the
# writes fail, not the physics
pytestmark = pytest.mark.usefixtures("shared_models")




def snapshot(*dirs: Path) -> dict[str, bytes]:
    return {
        str(p): p.read_bytes() for d in dirs if d.is_dir() for p in sorted(d.rglob("*")) if p.is_file()
    }


def temporaries(*dirs: Path) -> list[Path]:
    return [p for d in dirs if d.is_dir() for p in d.rglob("*") if is_temporary(p)]


def refused(args: list[str], *words: str) -> str:
    rc, out, err = cli(*args)
    assert rc == 2, (rc, err)
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uarm-tui"), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("finished")
    here = os.getcwd()
    os.chdir(d)
    try:
        rc, _, err = cli(*TRAIN, "--episodes", "1500")
    finally:
        os.chdir(here)
    assert rc == 0, err
    return d


@pytest.fixture
def work(tmp_path, monkeypatch, finished_run):
    """A working directory holding a finished run: out/seed0.{npz,episodes.csv,log} and replays/."""
    for name in ("out", "replays"):
        shutil.copytree(finished_run / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


class FakeDisk:
    """Stands in for the file system under every save: ``free`` bytes left (None: unlimited),
    or file creation refused with ``refuse`` (an errno) in the directories ``where``."""

    def __init__(self, free: int | None = None, refuse: int | None = None, where: tuple[Path, ...] = ()) -> None:
        self.free = free
        self.refuse = refuse
        self.where = tuple(p.resolve() for p in where)
        self.real_mkstemp, self.real_fdopen = tempfile.mkstemp, os.fdopen

    def mkstemp(self, *args, **kwargs):
        d = Path(kwargs.get("dir") or ".").resolve()
        if self.refuse is not None and (not self.where or d in self.where):
            raise OSError(self.refuse, os.strerror(self.refuse))
        return self.real_mkstemp(*args, **kwargs)

    def fdopen(self, fd, *args, **kwargs):
        return _Limited(self.real_fdopen(fd, *args, **kwargs), self)


class _Limited:
    def __init__(self, handle, disk: FakeDisk) -> None:
        self._handle, self._disk = handle, disk

    def write(self, data):
        size = len(data if isinstance(data, (bytes, bytearray, memoryview)) else data.encode("utf-8"))
        free = self._disk.free
        if free is not None and size > free:
            self._handle.write(data[:free])  # a partial write, then the disk is full
            self._disk.free = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        if free is not None:
            self._disk.free = free - size
        return self._handle.write(data)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._handle.close()

    def __getattr__(self, name):
        return getattr(self._handle, name)


@pytest.fixture
def fake_disk(monkeypatch):
    def install(**kwargs) -> FakeDisk:
        disk = FakeDisk(**kwargs)
        monkeypatch.setattr(atomic, "_mkstemp", disk.mkstemp)
        monkeypatch.setattr(atomic, "_fdopen", disk.fdopen)
        return disk

    return install


# --- in-process: a full disk wherever it happens ----------------------------------------
def _message_path(line: str) -> Path:
    return Path(line.removeprefix("uarm-tui: error: ").split(": ", 1)[0])


def test_full_disk_anywhere_in_a_run_is_one_line_and_keeps_the_old_files(work, fake_disk):
    """The disk fills after N bytes, for N from 0 to just short of what the run writes:
    at the CSV header, in the stream of rows or log lines, in a replay, in the table,
    or in the final test's replay (after the commit). Every time: one line, exit 2,
    no temporary file left, and the previous run's files intact (or, when only the
    last replay failed, the new run completely saved)."""
    disk = fake_disk(free=10**9)
    assert cli(*TRAIN, "--force", "--episodes", "1500")[0] == 0
    used = 10**9 - disk.free
    failed_in: set[str] = set()
    for free in sorted({0, 100, 5_000, *(int(used * f) for f in (0.2, 0.4, 0.6, 0.7, 0.8, 0.9)), used - 100}):
        before = snapshot(work / "out", work / "replays")
        disk.free = free
        rc, out, err = cli(*TRAIN, "--force", "--episodes", "1500")
        disk.free = 10**9
        assert rc == 2 and out == "", (free, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "no space left on device" in lines[0] and "Traceback" not in err, (free, err)
        assert not temporaries(work / "out", work / "replays"), free
        name = _message_path(lines[0]).name
        failed_in.add(next(k for k in (".episodes.csv", ".log", ".npz", ".jsonl") if k in name))
        after = snapshot(work / "out", work / "replays")
        for path, data in before.items():
            if "-test" in name and "/out/" in path:  # only the final test's replay failed: the run itself is saved
                continue
            assert after[path] == data, f"the disk filled after {free} bytes and {path} changed"
        for path in set(after) - set(before):  # replays saved before the disk filled: complete ones only
            assert path.endswith(".jsonl") and "/replays/" in path, path
            load_replay(path)
        assert load_table(work / "out" / "seed0.npz").manifest["progress"]["episodes"] == 1500
    assert failed_in == {".episodes.csv", ".log", ".npz", ".jsonl"}, failed_in


def test_full_disk_during_a_replay_save_names_the_replay(work, fake_disk):
    fake_disk(free=0)
    rc, _, err = cli("test", "--table", "out/seed0.npz", "--record", "replays/mine.jsonl")
    assert rc == 2 and "no space left on device" in err
    assert not is_temporary(_message_path(err.strip()))


def test_every_budget_in_a_fine_sweep_fails_cleanly(work, fake_disk):
    """No byte count at which the disk fills leaves a half-written file under a real name."""
    before = snapshot(work / "out")
    for free in range(0, 3000, 500):
        disk = fake_disk(free=free)
        rc, _, err = cli(*TRAIN, "--force", "--episodes", "30", "--no-replays")
        assert rc == 2 and "no space left on device" in err, (free, err)
        assert snapshot(work / "out") == before and not temporaries(work / "out"), free
        disk.free = None


def test_full_disk_at_fsync_is_caught_too(work, monkeypatch):
    """Some file systems report ENOSPC only when the data is flushed."""
    before = snapshot(work / "out")

    def fsync(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", fsync)
    refused([*TRAIN, "--force", "--episodes", "20", "--no-replays"], "no space left on device", "out/seed0")
    monkeypatch.undo()
    assert snapshot(work / "out") == before and not temporaries(work / "out")


@pytest.mark.parametrize("directory", ["out", "replays"])  # --out-dir, --replays-dir
@pytest.mark.parametrize("code, words", [(errno.EROFS, "read-only file system"), (errno.EACCES, "permission denied")])
def test_read_only_output_dir_is_refused_before_training(work, fake_disk, directory, code, words):
    before = snapshot(work / "out", work / "replays")
    fake_disk(refuse=code, where=(work / directory,))
    refused([*TRAIN, "--force", "--episodes", "20"], directory, "not writable", words)
    assert snapshot(work / "out", work / "replays") == before


def test_read_only_directory_for_test_record(work, fake_disk):
    (work / "ro").mkdir()
    fake_disk(refuse=errno.EROFS, where=(work / "ro",))
    refused(["test", "--table", "out/seed0.npz", "--record", "ro/t.jsonl"], "ro", "read-only file system")
    assert list((work / "ro").iterdir()) == []


def test_save_table_into_a_read_only_directory_keeps_the_old_file(work, fake_disk):
    old = (work / "out" / "seed0.npz").read_bytes()
    loaded = load_table(work / "out" / "seed0.npz")
    fake_disk(refuse=errno.EROFS)
    with pytest.raises(UarmError, match="read-only file system"):
        save_table(work / "out" / "seed0.npz", loaded.values, loaded.manifest)
    assert (work / "out" / "seed0.npz").read_bytes() == old


# --- devices as targets --------------------------------------------------------------------
@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full")
def test_dev_full_is_never_written(work, tmp_path):
    refused([*TRAIN, "--out-dir", "/dev/full"], "/dev/full", "not a directory")
    refused(["test", "--table", "out/seed0.npz", "--record", "/dev/full", "--force"], "/dev/full", "not a regular file")
    refused(["test", "--table", "out/seed0.npz", "--record", "/dev/full"], "/dev/full", "not a regular file")
    loaded = load_table(work / "out" / "seed0.npz")
    with pytest.raises(UarmError, match="not a regular file"):
        save_table(Path("/dev/full"), loaded.values, loaded.manifest)
    # an output name that is a link to /dev/full is refused before any training
    (work / "out" / "seed0.log").unlink()
    (work / "out" / "seed0.log").symlink_to("/dev/full")
    before = snapshot(work / "out")
    refused([*TRAIN, "--force", "--episodes", "5"], "not a regular file")
    assert snapshot(work / "out") == before


# --- for real: a read-only mount, a full tmpfs, or chmod when not root ---------------------------
def _mount(*args: str) -> bool:
    try:
        return subprocess.run(["mount", *args], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


@contextlib.contextmanager
def tmpfs(path: Path, size: str):
    path.mkdir()
    if not _mount("-t", "tmpfs", "-o", f"size={size},mode=0755", "tmpfs", str(path)):
        pytest.skip("cannot mount a tmpfs here (not root, or no CAP_SYS_ADMIN); the in-process tests above cover it")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True, timeout=10)


def test_really_read_only_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with contextlib.ExitStack() as stack:
        if os.geteuid() != 0:
            d = tmp_path / "ro"
            d.mkdir()
            rc, _, err = cli("train", "--out-dir", "ro", "--replays-dir", "ro/replays", "--episodes", "1500", "--json")
            assert rc == 0, err
            d.chmod(0o555)
            (d / "replays").chmod(0o555)
            stack.callback(lambda: (d.chmod(0o755), (d / "replays").chmod(0o755)))
        else:
            d = stack.enter_context(tmpfs(tmp_path / "ro", "8m"))
            rc, _, err = cli("train", "--out-dir", "ro", "--replays-dir", "ro/replays", "--episodes", "1500", "--json")
            assert rc == 0, err
            if not _mount("-o", "remount,ro", str(d)):
                pytest.skip("cannot remount read-only here")
        before = snapshot(d)
        refused(["train", "--out-dir", "ro", "--replays-dir", "elsewhere", "--force", "--episodes", "5"], "ro", "not writable")
        refused(["train", "--out-dir", "out", "--replays-dir", "ro/replays", "--episodes", "5"], "ro/replays", "not writable")
        refused(["test", "--table", "ro/seed0.npz", "--record", "ro/replays/x.jsonl"], "ro/replays", "not writable")
        assert cli("test", "--table", "ro/seed0.npz", "--json")[0] == 0  # reading still works
        assert snapshot(d) == before


def test_really_full_disk(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with tmpfs(tmp_path / "small", "1m") as d:
        rc, _, err = cli("train", "--out-dir", "small", "--replays-dir", "small/replays", "--episodes", "1500", "--json")
        assert rc == 0, err
        before = snapshot(d)
        fd = os.open(d / "filler", os.O_WRONLY | os.O_CREAT)
        try:  # fill the disk up, then give back a few kilobytes
            while True:
                os.write(fd, b"\0" * 4096)
        except OSError as exc:
            assert exc.errno == errno.ENOSPC
        os.ftruncate(fd, max(0, os.fstat(fd).st_size - 16384))
        os.close(fd)
        line = refused(["train", "--out-dir", "small", "--replays-dir", "small/replays", "--force", "--episodes", "1500"],
                       "no space left on device")
        assert "small/" in line
        after = snapshot(d)
        for name, data in before.items():
            assert after[name] == data, name
        assert not temporaries(d)
        load_table(d / "seed0.npz")
