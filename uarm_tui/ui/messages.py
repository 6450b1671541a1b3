"""Messages from the training worker thread to the training screen: one class per event.

Episode batches are never replaced (every finished episode reaches the
metrics); frames are, because only the newest picture matters.
"""

from __future__ import annotations

from pathlib import Path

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
