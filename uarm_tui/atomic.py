"""Atomic file writes: a temporary file in the same directory, fsync, then ``os.replace``.

A reader therefore sees either the previous complete file or the new complete
file, never a partial one. Temporary files are named ``.<name>.tmp-<random>`` so
that no loader or listing mistakes them for real files.
"""

from __future__ import annotations

import errno
import os
import tempfile
import time
from pathlib import Path
from typing import Callable, IO

from uarm_tui.errors import UarmError

TMP_MARK = ".tmp-"

# Test-only pause point: when UARM_TUI_PAUSE_IN_SAVE names a file suffix (or "*"),
# a save sleeps after writing half of its data, so a test can SIGKILL it mid-write.
_PAUSE_ENV = "UARM_TUI_PAUSE_IN_SAVE"


def is_temporary(path: str | Path) -> bool:
    """True for the leftovers of an interrupted atomic write."""
    name = Path(path).name
    return name.startswith(".") and TMP_MARK in name


def describe_os_error(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "no space left on device"
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return "permission denied (read-only?)"
    return exc.strerror or str(exc)


def ensure_dir(directory: str | Path) -> Path:
    """Create an output directory, or explain in one line why it cannot be used."""
    d = Path(directory)
    try:
        if d.exists() and not d.is_dir():
            raise UarmError("exists and is not a directory", d)
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UarmError(f"cannot create directory: {describe_os_error(exc)}", d) from None
    if not os.access(d, os.W_OK | os.X_OK):
        raise UarmError("directory is not writable", d)
    return d


def _maybe_pause(target: Path, handle: IO[bytes]) -> None:
    wanted = os.environ.get(_PAUSE_ENV)
    if wanted and (wanted == "*" or target.name.endswith(wanted)):
        handle.flush()
        marker = os.environ.get("UARM_TUI_PAUSE_MARKER")
        if marker:
            Path(marker).write_text(str(target))
        time.sleep(float(os.environ.get("UARM_TUI_PAUSE_SECONDS", "30")))


def write_atomic(target: str | Path, write: Callable[[IO[bytes]], None]) -> Path:
    """Write ``target`` atomically; ``write`` receives a binary file handle."""
    target = Path(target)
    directory = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise UarmError("is a directory", target)
    fd = -1
    tmp_name = ""
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}{TMP_MARK}", dir=directory)
        with os.fdopen(fd, "wb") as handle:
            fd = -1
            write(_PausingWriter(handle, target))
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, target)
        tmp_name = ""
        _fsync_dir(directory)
    except OSError as exc:
        raise UarmError(f"cannot write: {describe_os_error(exc)}", target) from None
    finally:
        if fd >= 0:
            os.close(fd)
        if tmp_name:
            try:
                os.unlink(tmp_name)
            except OSError:
                pass
    return target


def write_bytes_atomic(target: str | Path, data: bytes) -> Path:
    return write_atomic(target, lambda h: h.write(data))


def write_text_atomic(target: str | Path, text: str) -> Path:
    return write_bytes_atomic(target, text.encode("utf-8"))


def _fsync_dir(directory: Path) -> None:
    try:
        dfd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


class _PausingWriter:
    """Wraps a file handle so the test-only pause point fires after the first half."""

    def __init__(self, handle: IO[bytes], target: Path) -> None:
        self._handle = handle
        self._target = target
        self._paused = False

    def write(self, data: bytes) -> int:
        if not self._paused and os.environ.get(_PAUSE_ENV):
            half = len(data) // 2
            self._handle.write(data[:half])
            self._paused = True
            _maybe_pause(self._target, self._handle)
            return half + self._handle.write(data[half:])
        return self._handle.write(data)

    def __getattr__(self, name: str):  # flush, fileno, tell, seek for numpy
        return getattr(self._handle, name)
