"""How the project starts worker processes (sweep workers, parallel actors)."""

from __future__ import annotations

import multiprocessing
from typing import Any

LIFELINE = "uarm_tui.hosting.forkserver_lifeline"  # a preload module: the fork server dies with its parent


def start_method() -> str:
    """'forkserver' where there is one (workers fork from a clean server that has already
    imported the simulator, so they start fast and inherit no threads or locks), else 'spawn'."""
    return "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"


def worker_context(preload: list[str]) -> Any:
    """A multiprocessing context of :func:`start_method`, its fork server preloading ``preload``
    (a fork server skips a module it cannot import without a word, so name them by
    their dotted paths and list :data:`LIFELINE` first)."""
    method = start_method()
    ctx = multiprocessing.get_context(method)
    if method == "forkserver":
        ctx.set_forkserver_preload(preload)
    return ctx
