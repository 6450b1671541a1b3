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


def best_rate(work: Callable[[], int], repeat: int, clock: Callable[[], float] = time.perf_counter) -> float:
    """Best of ``repeat`` runs, in units of work per second (``clock``: wall time by
    default; ``time.process_time`` for CPU time on a loaded machine)."""
    best = 0.0
    for _ in range(repeat):
        t0 = clock()
        n = work()
        best = max(best, n / max(clock() - t0, 1e-9))
    return best


def where(pinned: str) -> str:
    """``CPython 3.11.4, x86_64, pinned to CPU 1 of 2``: the machine line every benchmark prints first."""
    return f"{platform.python_implementation()} {platform.python_version()}, {platform.machine()}, {pinned}"


def median_interval(values: "list[float | None]", digits: int = 0) -> str:
    """``3,383 [2,585, 3,843] over 10 runs (10 reached)``: the median of per-seed figures
    (``None``: never, counted as infinity) with the sweep report's 95 % percentile-bootstrap
    interval (bootstrap generator seeded 0, so the line reproduces)."""
    import math

    import numpy as np

    from uarm_tui.sweep.report import bootstrap_median

    est = bootstrap_median([math.inf if v is None else float(v) for v in values], np.random.default_rng(0))
    if est is None:
        return "no runs"

    def show(v: float) -> str:
        return "never" if math.isinf(v) else f"{v:,.{digits}f}"

    return f"{show(est.median)} [{show(est.ci_low)}, {show(est.ci_high)}] over {est.n} runs ({est.reached} reached)"
