"""What passes between the UI thread and the training session's worker: commands in, events out."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Callable, Protocol

from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.ui.models.history import EpisodeSummary
from uarm_tui.ui.models.live_frame import LiveFrame


class Publisher(Protocol):
    """What the worker tells the screen: one method per event."""

    def episodes(self, batch: tuple[EpisodeSummary, ...]) -> None: ...
    def frame(self, frame: LiveFrame) -> None: ...
    def saved(self, path: Path) -> None: ...
    def failed(self, text: str) -> None: ...
    def stopped(self, text: str) -> None: ...
    def replaced(self, text: str) -> None: ...


class Aborted(Exception):
    """Unwinds an episode that a reset, a load or quitting makes pointless."""


@dataclasses.dataclass(frozen=True)
class Save:
    """Save the table, its CSV and log to a new name in ``directory``."""

    directory: Path


@dataclasses.dataclass(frozen=True)
class Ask:
    """Run ``question(run)`` on the worker at a safe point; ``answer`` gets the
    result there (it must hand it to the UI thread itself, and the result must be
    the caller's own: a copy, never the live values)."""

    question: Callable[[TrainingRun], Any]
    answer: Callable[[Any], None]


@dataclasses.dataclass(frozen=True)
class Replace:
    """Switch to another run state; ``source`` is its table file (its CSV and log come along)."""

    state: RunState | None  # None: empty values, the settings, seed and learner of now
    text: str
    source: Path | None = None


Command = Save | Ask | Replace
KEEPS_THE_EPISODE = (Save, Ask)  # commands run mid-episode without aborting it
