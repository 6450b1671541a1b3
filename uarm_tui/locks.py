"""Exclusive locks that die with their holder: ``flock`` on an open file.

Two writers use them: a sweep locks its ``results.csv`` itself (sweep/results.py),
and ``train`` and the dashboard's saves lock a run's *name* (``.NAME.lock`` next
to ``NAME.npz``, learn/outputs.py) for as long as they write that name's files.
The kernel drops a ``flock`` the moment its holder dies, SIGKILL included, so a
lock left by a killed run never blocks anyone: its file stays behind, unlocked,
and the next writer simply takes it. A live holder is found out at once (never
waited for), and its lock file says who it is (pid, command, since when).

Where there is no ``fcntl`` (not POSIX) every lock is granted: no protection.
"""

from __future__ import annotations

import datetime
import os
from pathlib import Path

from uarm_tui.atomic import describe_os_error
from uarm_tui.errors import UarmError

LOCK_SUFFIX = ".lock"
LOCK_ATTEMPTS = 10  # reopen after finding the file unlinked meanwhile (by the lock's previous holder)
MAX_HOLDER_BYTES = 200  # what is read of another holder's lock file (only to name it)


def try_lock(fd: int) -> bool:
    """An exclusive ``flock`` without waiting (always granted where there is none)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    return True


def same_file(fd: int, path: Path) -> bool:
    """Is ``path`` still the file open as ``fd`` (not unlinked or replaced meanwhile)?"""
    try:
        here, there = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (here.st_dev, here.st_ino) == (there.st_dev, there.st_ino)


def lock_path(directory: Path, stem: str) -> Path:
    """``DIR/.NAME.lock``: hidden, and no listing or loader of tables takes it for one."""
    return Path(directory) / f".{stem}{LOCK_SUFFIX}"


def is_lock_file(path: str | Path) -> bool:
    name = Path(path).name
    return name.startswith(".") and name.endswith(LOCK_SUFFIX)


def holder_text(what: str) -> str:
    """What a lock file says of its holder: ``pid 1234, uarm-tui train, since 11:49:28 UTC``."""
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    return f"pid {os.getpid()}, {what}, since {now}"


NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)  # a planted link is refused, never written through


def _open(path: Path) -> int:
    """The lock file, created if need be; read-only if it is someone else's (a stale one
    in a shared directory): a ``flock`` needs no write access, only the holder's note does."""
    try:
        return os.open(path, os.O_RDWR | os.O_CREAT | NOFOLLOW, 0o666)
    except PermissionError:
        return os.open(path, os.O_RDONLY | NOFOLLOW)


class FileLock:
    """An exclusive lock on a lock file, held until :meth:`release` (or the process ends).

    Releasing removes the file while still holding the lock, so a writer that had
    opened the old file notices (``same_file``) and locks a fresh one instead."""

    def __init__(self, path: Path, fd: int) -> None:
        self.path = path
        self._fd = fd

    @classmethod
    def try_acquire(cls, path: Path, holder: str) -> "FileLock | None":
        """The lock, with ``holder`` written into its file; ``None`` if a live process holds it."""
        path = Path(path)
        for _ in range(LOCK_ATTEMPTS):
            try:
                fd = _open(path)
            except OSError as exc:
                raise UarmError(f"cannot create the lock file: {describe_os_error(exc)}", path) from None
            if not try_lock(fd):
                os.close(fd)
                return None
            if same_file(fd, path):
                lock = cls(path, fd)
                lock._write(holder)
                return lock
            os.close(fd)  # locked a file its holder had just removed: lock the new one
        return None

    def _write(self, holder: str) -> None:
        data = (holder + "\n").encode("utf-8", "replace")[:MAX_HOLDER_BYTES]
        try:
            os.ftruncate(self._fd, 0)
            os.pwrite(self._fd, data, 0)
        except OSError:  # the lock holds all the same; only the note of who holds it is missing
            pass

    @property
    def held(self) -> bool:
        return self._fd >= 0

    def release(self) -> None:
        if self._fd < 0:
            return
        if same_file(self._fd, self.path):
            try:
                os.unlink(self.path)
            except OSError:
                pass
        os.close(self._fd)
        self._fd = -1

    def __enter__(self) -> "FileLock":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __del__(self) -> None:  # never released (an error in between): at least let go of it
        if getattr(self, "_fd", -1) >= 0:
            os.close(self._fd)
            self._fd = -1


def read_holder(path: Path) -> str:
    """Who holds a lock, as its file says (one printable line), or ``another process``."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | NOFOLLOW)  # never blocks, even on a planted pipe
    except OSError:
        fd = -1
    raw = b""
    if fd >= 0:
        try:
            raw = os.read(fd, MAX_HOLDER_BYTES)
        except OSError:
            pass
        finally:
            os.close(fd)
    line = raw.decode("utf-8", "replace").split("\n", 1)[0]
    text = "".join(c for c in line if c.isprintable()).strip()
    return text or "another process"
