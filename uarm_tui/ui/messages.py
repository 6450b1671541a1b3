"""Messages from the dashboard's workers to its screens: one class per event.

The one event style of the dashboard: every piece of work off the event loop is
a Textual worker (``@work(thread=True)``) that reports by posting one of these
(``post_message`` is thread-safe), and every screen handles them with
``@on(MessageClass)``. Episode batches are never replaced (every finished
episode reaches the metrics); frames are, because only the newest picture matters.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from textual.message import Message

from uarm_tui.ui.models.history import EpisodeSummary
from uarm_tui.ui.models.session import LiveFrame


class EpisodesFinished(Message):
    def __init__(self, batch: tuple[EpisodeSummary, ...]) -> None:
        super().__init__()
        self.batch = batch


class FrameReady(Message):
    def __init__(self, frame: LiveFrame) -> None:
        super().__init__()
        self.frame = frame

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, FrameReady)


class TableSaved(Message):
    """A save finished: the table is at ``path``."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path


class SessionFailed(Message):
    """A table command failed (a save that could not be written): one line to show."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class TrainingStopped(Message):
    """The worker paused training by itself (stopping rule, ``max_episodes``)."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class TableReplaced(Message):
    """The session now trains another table (reset or loaded)."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class QStarReady(Message):
    """The Q* computation finished (or was refused, or failed: the watch's note says)."""


class DistanceMeasured(Message):
    """The distance to Q* was measured now (between episodes): every sample so far."""

    def __init__(self, distances: tuple[tuple[int, float], ...]) -> None:
        super().__init__()
        self.distances = distances


class TableLoaded(Message):
    """A table from the load dialog was read and validated, with its history."""

    def __init__(self, loaded: Any, history: Any, about: str) -> None:
        super().__init__()
        self.loaded, self.history, self.about = loaded, history, about


class LoadFailed(Message):
    """A table could not be loaded: one line to show."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class HistoryRead(Message):
    """The opened table's episode CSV was read (``table_switches``: how many switches
    the screen had made when the read began; an older table's history is dropped)."""

    def __init__(self, history: Any, about: str, table_switches: int) -> None:
        super().__init__()
        self.history, self.about, self.table_switches = history, about, table_switches


class RaceUpdated(Message):
    """Every racing learner's news since the last one (never replaced: it carries episodes)."""

    def __init__(self, updates: tuple[Any, ...]) -> None:
        super().__init__()
        self.updates = updates


class ScenePrepared(Message):
    """The scene's model is built: ``ctx`` carries it."""

    def __init__(self, ctx: Any) -> None:
        super().__init__()
        self.ctx = ctx


class ReplaysListed(Message):
    """The valid replays of a directory, each with a line about it, for the picker."""

    def __init__(self, directory: Path, entries: list[tuple[Path, str]], replace: Any) -> None:
        super().__init__()
        self.directory, self.entries, self.replace = directory, entries, replace


class ReplayLoaded(Message):
    """A replay was read and validated: show it (in place of ``replace``, if given)."""

    def __init__(self, replay: Any, directory: Path, replace: Any) -> None:
        super().__init__()
        self.replay, self.directory, self.replace = replay, directory, replace


class PlayFinished(Message):
    """A played episode was compared (optimum, the arm's greedy episode) and saved."""

    def __init__(self, line: str, saved: Path | None, note: str) -> None:
        super().__init__()
        self.line, self.saved, self.note = line, saved, note


class ScreenPublisher:
    """The session's :class:`~uarm_tui.ui.models.session.Publisher`: posts to a widget (thread-safe)."""

    def __init__(self, target) -> None:
        self.target = target

    def episodes(self, batch: tuple[EpisodeSummary, ...]) -> None:
        self.target.post_message(EpisodesFinished(batch))

    def frame(self, frame: LiveFrame) -> None:
        self.target.post_message(FrameReady(frame))

    def saved(self, path: Path) -> None:
        self.target.post_message(TableSaved(Path(path)))

    def failed(self, text: str) -> None:
        self.target.post_message(SessionFailed(text))

    def stopped(self, text: str) -> None:
        self.target.post_message(TrainingStopped(text))

    def replaced(self, text: str) -> None:
        self.target.post_message(TableReplaced(text))
