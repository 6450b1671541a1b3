"""How a screen adapts to the terminal's size (one rule for every screen)."""

from __future__ import annotations

from textual.geometry import Size
from textual.screen import Screen

from uarm_tui.ui.screens.too_small import show_size_note
from uarm_tui.ui.widgets.keybar import wrap_keys_class

COMPACT_BELOW = (100, 34)  # narrower or shorter terminals get the compact layout


def adapt(screen: Screen, size: Size) -> None:
    """``-compact`` below :data:`COMPACT_BELOW`; ``-wrapkeys`` where the footer would cut keys off."""
    w, h = COMPACT_BELOW
    screen.set_class(size.width < w or size.height < h, "-compact")
    wrap_keys_class(screen, size.width)
    show_size_note(screen, size)
