"""Stand-in training runs for the sweep tests: rows computed from the settings in
microseconds, so the engine, the results file and the executors can be tested
without training. Module level, so process-pool workers and Ray tasks import them."""

from __future__ import annotations

import os
import time
from pathlib import Path

from uarm_tui.sweep.results import summary_columns
from uarm_tui.sweep.worker import guarded

FAIL_SEED = 13  # fake_task raises for this seed
# The tasks below take their marker files from ``run.save_to`` (which the fakes never
# write to): environment variables would not reach workers forked from a fork server
# started earlier in the session.


def fake_summary(run):
    """Figures that depend on every setting, so a row mixed up with another shows."""
    if run.seed == FAIL_SEED:
        raise ValueError(f"seed {run.seed} is unlucky")
    values = {name: None for name in summary_columns()}
    eps = float(run.learn["epsilon"])
    values.update(
        episodes=100 + run.seed, successes=run.seed, steps=1000 + 7 * run.seed, first_success=10 + run.seed,
        first_optimal=None if run.seed % 4 == 3 else 20 + run.seed + int(eps * 100), stop_reason="stopping_rule",
        stopped_by_rule=True, greedy_success=True, greedy_actions=5, greedy_return=12.0, greedy_optimal=True,
        least_actions=5, best_return=12.0, visited_states=len(run.agent) + run.seed,
        table_checksum=f"{run.key}{run.agent}", wall_time=0.001,
    )
    curves = {"first": 1, "success": [False, True], "reward": [-3.0, 12.0], "actions": [9, 5], "explorations": [3, 0]}
    return values, curves if run.keep_curves else None


def fake_task(run):
    return guarded(run, fake_summary)


def crash_once_task(run):
    """Kills its own process the first time (a lost worker), then behaves."""
    marker = Path(f"{run.save_to}.crashed")
    if run.seed == 1 and not marker.exists():
        marker.write_text("crashed once")
        os._exit(1)
    return fake_task(run)


def slow_task(run):
    """Seed 2 announces that it runs (``SAVE_TO.running``), then takes half a second;
    every other run takes 0.05 s, so the rest of a 40-run grid outlasts that half
    second on the other worker and a Ctrl-C meanwhile always finds runs left."""
    if run.seed == 2:
        Path(f"{run.save_to}.running").write_text("running")
        time.sleep(0.5)
    else:
        time.sleep(0.05)
    return fake_task(run)


def crash_always_task(run):
    """Seed 1 kills its process every time."""
    if run.seed == 1:
        os._exit(1)
    return fake_task(run)


def crash_every_task(run):
    """Every run kills its process: workers that cannot work at all."""
    os._exit(1)


MARKED_SECONDS = 2.0


def marked_task(run):
    """Writes when it started (``SAVE_TO.started``: ``time.monotonic()``, one clock for every
    process of the machine), then takes ``MARKED_SECONDS``."""
    Path(f"{run.save_to}.started").write_text(repr(time.monotonic()))
    time.sleep(MARKED_SECONDS)
    return fake_task(run)


def noisy_task(run):
    """Writes to file descriptor 1 as Ray's processes do when a worker dies."""
    os.write(1, b"(raylet) A worker died or was killed while executing a task by an unexpected system error.\n")
    return fake_task(run)


def ctrl_c_after_first_row(path):
    """A started thread that presses Ctrl-C (SIGINT to this process) once ``path`` holds a row."""
    import signal
    import threading

    def press():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if path.exists() and path.read_bytes().count(b"\n") >= 2:
                break
            time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)

    presser = threading.Thread(target=press)
    presser.start()
    return presser
