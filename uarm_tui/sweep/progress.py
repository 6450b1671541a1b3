"""The sweep's progress display: done of total, a bar, the time left, runs/s and failures, on stderr.

Shown only when stderr is a terminal (and not for ``--json`` or ``--quiet``);
otherwise every call is a no-op, so a log or a pipe gets no escape codes. Drawn
by the shared ``uarm_tui.progress.StatusLine``, which drops the least important
fields first on a narrow terminal.
"""

from __future__ import annotations

from typing import Any

from uarm_tui.numbers import count, duration, per_second
from uarm_tui.progress import Field, Status, StatusLine, eta, progress_count


class SweepProgress:
    def __init__(self, total: int, enabled: bool, executor: str = "", console: Any = None) -> None:
        self.total = total
        self.enabled = enabled and total > 0
        self.executor = executor
        self.done = 0
        self.failed = 0
        self.line = StatusLine(self.enabled, self.status, console=console)

    def status(self) -> Status:
        elapsed = self.line.elapsed
        fields = [
            Field(f"sweep ({self.executor})" if self.executor else "sweep", 70),
            Field(progress_count(self.done, self.total, "runs"), 100),
            Field(per_second(self.done / elapsed if elapsed > 0 else 0.0, "run"), 30),
            Field(f"{count(self.failed)} failed", 85),
            Field(f"{duration(elapsed)} taken", 20),
            Field(eta(self.done, self.total, elapsed), 90),
        ]
        return Status(self.done, self.total, fields)

    def __enter__(self) -> "SweepProgress":
        self.line.__enter__()
        return self

    def advance(self, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)

    def __exit__(self, *exc: Any) -> None:
        self.line.__exit__(*exc)
