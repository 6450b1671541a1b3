"""Messages from the training worker thread to the training screen.

Episode batches are never replaced (every finished episode reaches the
metrics); frames are, because only the newest picture matters.
"""

from __future__ import annotations

from textual.message import Message

from uarm_tui.ui.history import EpisodeSummary
from uarm_tui.ui.session import LiveFrame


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


class SessionNotice(Message):
    """``kind``: saved, error, stopped, replaced."""

    def __init__(self, kind: str, text: str) -> None:
        super().__init__()
        self.kind = kind
        self.text = text


class ScreenPublisher:
    """The session's :class:`~uarm_tui.ui.session.Publisher`: posts to a widget (thread-safe)."""

    def __init__(self, target) -> None:
        self.target = target

    def episodes(self, batch: tuple[EpisodeSummary, ...]) -> None:
        self.target.post_message(EpisodesFinished(batch))

    def frame(self, frame: LiveFrame) -> None:
        self.target.post_message(FrameReady(frame))

    def notice(self, kind: str, text: str) -> None:
        self.target.post_message(SessionNotice(kind, text))
