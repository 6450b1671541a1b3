"""A live status line on stderr while the exact solver works (large scenes and
random layouts take seconds): layouts solved of all (when there are several),
states expanded, elapsed time. Shown only when stderr is a terminal; ``train``
uses it too, through the solver's ``progress`` callback. Drawn by the shared
``uarm_tui.progress.StatusLine``."""

from __future__ import annotations

import sys
from typing import Any

from uarm_tui.numbers import count, duration
from uarm_tui.progress import Field, Status, StatusLine, eta, progress_count


class SolverStatus:
    """``with SolverStatus(enabled) as status: solve(env, progress=status)``.
    A no-op when disabled (stderr not a terminal, or ``--json``/``--quiet``)."""

    def __init__(self, enabled: bool | None = None, what: str = "solving", console: Any = None) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.what = what
        self.layouts: int | None = None
        self.solved = 0
        self.expanded_before = 0
        self.current = -1
        self.last_expanded = 0
        self.line = StatusLine(self.enabled, self.status, transient=True, console=console)

    def status(self) -> Status:
        """What the line shows now: a bar over the layouts only when there are several."""
        several = self.layouts is not None and self.layouts > 1
        fields = [Field(self.what, 100)]
        if several:
            fields.append(Field(progress_count(self.solved, self.layouts, "layouts"), 95))
        fields.append(Field(f"{count(self.expanded_before + self.last_expanded)} states expanded", 60))
        fields.append(Field(f"{duration(self.line.elapsed)} taken", 40))
        if several:
            fields.append(Field(eta(self.solved, self.layouts, self.line.elapsed), 90))
        return Status(self.solved, self.layouts if several else None, fields)

    def __enter__(self) -> "SolverStatus":
        self.line.__enter__()
        return self

    def __call__(self, p: Any) -> None:
        """The solver's ``progress`` callback (a ``learn.solver.SolveProgress``)."""
        if not self.enabled:
            return
        if p.layout != self.current:  # a new layout: bank the last one's count
            self.expanded_before += self.last_expanded
            self.current, self.last_expanded = p.layout, 0
        self.last_expanded = p.expanded
        self.layouts, self.solved = p.layouts, p.solved

    def __exit__(self, *exc: Any) -> None:
        self.line.__exit__(*exc)
