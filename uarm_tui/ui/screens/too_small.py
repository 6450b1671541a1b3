"""Below the smallest size the dashboard is laid out for, say so on the screen.

At 60x15 the compact layout still draws, but panels that do not fit are left
out; without a word a user cannot tell a hidden panel from a missing one. Every
screen gets one line at the top naming the size needed (and the size now) while
the terminal is smaller, and loses it once the terminal is large enough.
"""

from __future__ import annotations

from textual.geometry import Size
from textual.screen import Screen
from textual.widgets import Static

MIN_SIZE = (80, 24)  # columns, rows: every panel shows its essential content from here


def size_note(size: Size) -> str:
    """``the dashboard needs 80x24 (this is 60x15): panels hidden`` (one line at 60
    columns), or ``""`` when the terminal is large enough."""
    w, h = MIN_SIZE
    if size.width >= w and size.height >= h:
        return ""
    return f"the dashboard needs {w}x{h} (this is {size.width}x{size.height}): panels hidden"


class SizeNote(Static):
    DEFAULT_CSS = """
    SizeNote {
        dock: top;
        height: auto;
        background: $warning;
        color: $text;
        text-style: bold;
        padding: 0 1;
    }
    """


def show_size_note(screen: Screen, size: Size) -> None:
    """Show, update or hide ``screen``'s note for a terminal of ``size``."""
    text = size_note(size)
    found = screen.query(SizeNote)
    if found:
        note = found.first()
        note.update(text)
        note.display = bool(text)
    elif text:
        screen.mount(SizeNote(text, markup=False))
