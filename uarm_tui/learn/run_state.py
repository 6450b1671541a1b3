"""Where a training run starts: the one type the trainer, the run and the dashboard take.

A new run is ``RunState(learn, seed, agent)``; a resumed one also carries what
its table file saved: the values, the progress, the history of the runs that
trained it and why the last one stopped (:meth:`RunState.resume`).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from uarm_tui.learn.config import LearnConfig

if TYPE_CHECKING:
    from uarm_tui.learn.storage import LoadedTable
    from uarm_tui.learn.values import LearnedValues


@dataclasses.dataclass
class Progress:
    """Everything a resumed run needs besides the table (saved in its manifest)."""

    episodes: int = 0
    successes: int = 0
    steps: int = 0
    first_success: int | None = None
    first_optimal: int | None = None


@dataclasses.dataclass(frozen=True)
class RunState:
    """A run's settings and, when it continues a table, that table's state.

    ``values`` None: fresh values (the learner's class makes them). ``progress``
    is copied by the trainer, never changed here."""

    learn: LearnConfig
    seed: int
    agent: str = "qlearning"
    values: "LearnedValues | None" = None
    progress: Progress | None = None
    history: tuple[dict[str, Any], ...] = ()
    stop_reason: str | None = None

    @classmethod
    def resume(
        cls, loaded: "LoadedTable", learn: LearnConfig | None = None, seed: int | None = None, agent: str | None = None
    ) -> "RunState":
        """Continue a saved table: its values, progress, history and stop, with
        ``learn`` (default the table's), ``seed`` and ``agent`` (default the table's)."""
        learn = loaded.learn if learn is None else learn
        return cls(
            learn, loaded.seed if seed is None else seed, agent or loaded.agent, loaded.values, Progress(**loaded.progress),
            tuple(loaded.manifest.get("history", [])), loaded.manifest.get("stop_reason"),
        )
