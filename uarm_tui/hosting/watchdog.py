"""A local Ray's processes die with the sweep (or the run) that started them.

``PR_SET_PDEATHSIG`` (see ``lifeline``) needs a hook in each process, and Ray
starts its own (GCS, raylet, its agents, its workers). After a ``SIGKILL`` of
the sweep, the raylet's agents were left running. So for a local Ray of its
own, the sweep starts this watchdog (``python -m uarm_tui.hosting.watchdog PID``,
in a session of its own so that a Ctrl-C does not reach it): it notes the
sweep's process tree twice a second and, once the sweep is gone, kills what
is left of that tree (each process only if its start time still matches, so a
reused process id is never hit). A sweep that ends normally stops it first.
Linux only (it reads ``/proc``); elsewhere it is not started.
"""

from __future__ import annotations

import os
import signal
import sys
import time

POLL_SECONDS = 0.5


def _stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/PID/stat`` after the command name (state first), or None."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def start_time(pid: int) -> str | None:
    """The process's start time (clock ticks since boot), None if it is gone or a zombie."""
    fields = _stat(pid)
    return None if fields is None or fields[0] == "Z" else fields[19]


def descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            fields = _stat(int(name))
            if fields is not None:
                children.setdefault(int(fields[1]), []).append(int(name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def watch(driver: int) -> None:
    born = start_time(driver)
    known: dict[int, str] = {}
    while born is not None and start_time(driver) == born:
        snapshot = {p: start_time(p) for p in descendants(driver) if p != os.getpid()}
        known = {p: t for p, t in snapshot.items() if t is not None}
        time.sleep(POLL_SECONDS)
    for pid, started in known.items():
        if start_time(pid) == started:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


def start(driver: int) -> object | None:
    """Start the watchdog of ``driver`` (Linux); returns its process, for :func:`stop`."""
    if not sys.platform.startswith("linux"):
        return None
    import subprocess

    return subprocess.Popen([sys.executable, "-m", "uarm_tui.hosting.watchdog", str(driver)],
                            start_new_session=True, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def stop(process: object | None) -> None:
    if process is not None:
        process.terminate()  # type: ignore[attr-defined]
        process.wait()  # type: ignore[attr-defined]


if __name__ == "__main__":
    watch(int(sys.argv[1]))
