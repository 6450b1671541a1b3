"""What every benchmark shares: one CPU-pinning rule, best-of-N timing, and the
line that says where the figures were measured.

The pinning rule: a benchmark runs on **one** CPU, the last one the process is
allowed (``--cpu N`` picks another), so that per-core figures are comparable
between benchmarks and between runs, and child processes (which inherit the
affinity) land on the same CPU as their parent.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Callable


def add_cpu_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: the last allowed one)")


def pin_to_one_core(cpu: int | None = None) -> str:
    """Run on a single CPU (default: the last one allowed) so figures are per core; says which."""
    try:
        allowed = sorted(os.sched_getaffinity(0))
        chosen = allowed[-1] if cpu is None else cpu
        os.sched_setaffinity(0, {chosen})
        return f"pinned to CPU {chosen} of {len(allowed)}"
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not Linux, or a bad --cpu
        return "not pinned (single-threaded, one core at a time)"


def best_rate(work: Callable[[], int], repeat: int) -> float:
    """Best of ``repeat`` runs, in units of work per second."""
    best = 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        n = work()
        best = max(best, n / (time.perf_counter() - t0))
    return best


def where(pinned: str) -> str:
    """``CPython 3.11.4, x86_64, pinned to CPU 1 of 2``: the machine line every benchmark prints first."""
    return f"{platform.python_implementation()} {platform.python_version()}, {platform.machine()}, {pinned}"
