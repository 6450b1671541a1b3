"""A bordered, titled panel that the zoom key can maximise to the whole screen."""

from __future__ import annotations

from textual.containers import Vertical


class Panel(Vertical):
    ALLOW_MAXIMIZE = True

    def __init__(self, *children, title: str = "", **kwargs) -> None:
        super().__init__(*children, **kwargs)
        self.border_title = title
