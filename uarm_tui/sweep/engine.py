"""The sweep loop: skip the finished keys, dispatch the rest, append each row as it comes.

Ctrl-C (once): no new run is dispatched; the runs already executing finish and
their rows are appended; then the sweep returns with ``interrupted`` set (the
command exits 130). Ctrl-C again: the running runs are cancelled (their rows
are lost, they are redone next time); every row already appended stays, and
:class:`SweepCancelled` carries the counts so far (``--json`` still prints them).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
from typing import Any, Callable, Iterator, Sequence

from uarm_tui.learn.interrupt import SigintLatch
from uarm_tui.sweep.executors import Executor
from uarm_tui.sweep.plan import Run
from uarm_tui.sweep.progress import SweepProgress
from uarm_tui.sweep.results import ResultsFile
from uarm_tui.sweep.worker import Outcome

PRESSED_TEXT = (
    "uarm-tui: Ctrl-C: dispatching no new runs; waiting for the running ones to finish and be recorded "
    "(Ctrl-C again cancels them; the same command resumes)"
)


class SweepLatch(SigintLatch):
    """The training latch, with the sweep's meaning of the first Ctrl-C."""

    pressed_text = PRESSED_TEXT


@dataclasses.dataclass
class SweepResult:
    total: int  # runs in the grid
    skipped: int  # already in the results file
    done: int = 0  # finished in this invocation (failures included)
    failed: int = 0
    interrupted: bool = False
    wall_time: float = 0.0

    @property
    def remaining(self) -> int:
        return self.total - self.skipped - self.done


class SweepCancelled(KeyboardInterrupt):
    """A second Ctrl-C cancelled the running runs; ``result`` counts what was recorded
    before (a ``KeyboardInterrupt`` still, for callers that only stop on it)."""

    def __init__(self, result: SweepResult) -> None:
        super().__init__()
        self.result = result


def run_sweep(
    runs: Sequence[Run],
    results: ResultsFile,
    executor: Executor,
    stop: Any,
    *,
    show_progress: bool = False,
    on_outcome: Callable[[Run, Outcome], None] | None = None,
) -> SweepResult:
    """Run every run whose key is not in ``results`` yet; ``stop`` is a latch (``.pressed``).
    ``on_outcome`` sees each outcome before its row is appended (``compare`` saves the
    run's curves there, so that a row in the file means its curves are saved too)."""
    started = time.perf_counter()
    todo = [r for r in runs if r.key not in results.keys]
    outcome_of = SweepResult(total=len(runs), skipped=len(runs) - len(todo))
    try:
        with results, SweepProgress(len(todo), show_progress, executor.name) as progress:
            for run, outcome in executor.results(todo, stop):
                if on_outcome is not None:
                    on_outcome(run, outcome)
                results.append(outcome.row)
                outcome_of.done += 1
                outcome_of.failed += int(outcome.failed)
                progress.advance(outcome.failed)
    except KeyboardInterrupt:
        outcome_of.interrupted = True
        outcome_of.wall_time = time.perf_counter() - started
        raise SweepCancelled(outcome_of) from None
    outcome_of.interrupted = bool(stop.pressed)
    outcome_of.wall_time = time.perf_counter() - started
    return outcome_of


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """While runs execute, whatever writes to file descriptor 1 goes to stderr instead:
    Ray's own lines (``(raylet) A worker died ...``, printed by its processes, which
    inherit the descriptor), a library's print. Stdout is kept for the command's own
    output, so ``--json`` prints one JSON object and nothing else."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no stdout at all
        yield
        return
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
