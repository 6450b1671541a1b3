"""One run of a sweep, wherever it executes: settings in, one results row out.

:func:`execute` is the whole task that a process-pool worker or a Ray task runs:
it rebuilds the scene and the learning settings from the run's plain data, calls
:func:`uarm_tui.learn.run.run_headless` (nothing shared with any other run) and
returns the row. A run that raises becomes a row with status ``error`` and the
exception's text, so one bad run never stops the sweep.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any, Callable, Mapping

from uarm_tui.sweep.plan import Run
from uarm_tui.sweep.results import row_for


@dataclasses.dataclass(frozen=True)
class Outcome:
    """A finished run: its results row and, if asked for, its per-episode curves."""

    row: Mapping[str, Any]
    curves: Mapping[str, Any] | None = None  # first, success, reward, actions, explorations

    @property
    def failed(self) -> bool:
        return self.row["status"] != "ok"


Task = Callable[[Run], Outcome]


def execute(run: Run) -> Outcome:
    """Train one run to its stop and summarise it (or record why it failed)."""
    return guarded(run, train)


def guarded(run: Run, fn: Callable[[Run], tuple[Mapping[str, Any], Mapping[str, Any] | None]]) -> Outcome:
    """``fn``'s summary as the run's row, or, if it raises, the error row."""
    started = time.perf_counter()
    try:
        summary, curves = fn(run)
    except Exception as exc:  # recorded in the row; the sweep goes on
        return failure(run, exc, time.perf_counter() - started)
    return Outcome(row_for(run, summary, None, float(summary["wall_time"])), curves)


def train(run: Run) -> tuple[Mapping[str, Any], Mapping[str, Any] | None]:
    """The one training run: ``run_headless`` on the run's scene, settings, seed and agent."""
    from uarm_tui.learn.config import learn_from_mapping
    from uarm_tui.learn.run import run_headless
    from uarm_tui.sim.factory import scene_from_mapping

    summary = run_headless(
        scene_from_mapping(run.scene), learn_from_mapping(run.learn), run.seed, run.agent,
        budget=run.budget, keep_curves=run.keep_curves, save_to=None if run.save_to is None else Path(run.save_to),
        force=True,  # a run killed before its row was written left its files: the rerun replaces them
    )
    curves = None
    if summary.curves is not None:
        c = summary.curves
        curves = {"first": c.first, "success": list(c.success), "reward": list(c.reward),
                  "actions": list(c.actions), "explorations": list(c.explorations)}
    return summary.row(), curves


def failure(run: Run, exc: BaseException, wall_time: float) -> Outcome:
    """The row of a run that raised: its settings, no figures, the error in one line."""
    text = getattr(exc, "problem", None) or str(exc)
    return Outcome(row_for(run, None, f"{type(exc).__name__}: {text}", round(wall_time, 4)))


def ignore_sigint() -> None:
    """In a worker: Ctrl-C goes to the whole terminal process group, but only the
    sweep's main process decides what it means (finish running tasks, or cancel)."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def pool_worker_init(learners: tuple[Any, ...] = ()) -> None:
    """A pool worker: Ctrl-C left to the sweep, and it ends when its parent does (a killed sweep);
    ``learners``, the parent's registry entries, are registered (a learner added at run time too)."""
    from uarm_tui.hosting.lifeline import die_with_parent
    from uarm_tui.learn.agents import register_learner

    ignore_sigint()
    die_with_parent()
    for entry in learners:
        register_learner(entry)


def ray_entry(task: Task, run: Run) -> Outcome:
    """The body of a Ray task: the same task, with Ctrl-C left to the driver."""
    ignore_sigint()
    return task(run)
