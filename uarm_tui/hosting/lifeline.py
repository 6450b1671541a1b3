"""Worker processes die with the sweep (or the run) that started them.

A sweep killed with SIGKILL cannot clean up; without this, its pool's idle
workers (blocked on a queue whose other end they also hold) and the fork server
stay alive for minutes. On Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` has the
kernel kill a process when its parent dies; elsewhere a daemon thread checks
once a second whether the parent is gone. The fork server's parent is the
sweep, and a worker's parent is the fork server, so the chain unwinds from the
sweep down.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # linux/prctl.h
CHECK_SECONDS = 1.0


def die_with_parent() -> None:
    """From now on, this process ends when its parent does (at once if it already has)."""
    parent = os.getppid()
    if sys.platform.startswith("linux") and _prctl_deathsig(signal.SIGKILL):
        if os.getppid() != parent:  # the parent died before the request was in place
            os._exit(1)
        return
    threading.Thread(target=_watch, args=(parent,), name="parent-watch", daemon=True).start()


def _prctl_deathsig(sig: int) -> bool:
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(CHECK_SECONDS)
    os._exit(1)
