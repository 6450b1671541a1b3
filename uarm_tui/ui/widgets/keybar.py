"""The keys of a screen on as many lines as they need: the footer of narrow terminals.

Textual's footer is one line and scrolls sideways out of sight, so at 80x24
keys at its end (load, reset, quit) could not be seen. Where the footer would
not fit, the screens show this bar instead (class ``-wrapkeys``): the same
bindings (those the footer shows), wrapped to the width.
"""

from __future__ import annotations

import dataclasses

from textual.binding import Binding

from uarm_tui.ui.widgets.lines import Line, LinesWidget, wrap

KEY_STYLE = "bold"
PALETTE = ("^p", "palette")


def key_phrases(app, bindings: list[Binding]) -> list[tuple[str, str]]:
    """``(key, description)`` for every binding the footer would show, plus the palette key."""
    out = []
    for b in bindings:
        if not b.show:
            continue
        key = app.get_key_display(dataclasses.replace(b, key=b.key.split(",")[0])) if app is not None else b.key.split(",")[0]
        out.append((key, b.description))
    return out + [PALETTE]


def draw_keys(pairs: list[tuple[str, str]], width: int) -> list[Line]:
    """``space run  e episode ...`` wrapped to ``width``; a key never parts from its word."""
    phrases = [(f"{key} {what}", "") for key, what in pairs]
    lines = wrap(phrases, width)
    keys = {f"{key} {what}": key for key, what in pairs}
    styled = []
    for line in lines:  # bold the key of each item (wrap keeps whole items together)
        out = Line()
        for part in line.plain.split("  "):
            if out.runs:
                out.append("  ")
            key = keys.get(part)
            if key is None:
                out.append(part)
            else:
                out.append(key, KEY_STYLE).append(part[len(key):])
        styled.append(out)
    return styled


def footer_fits(pairs: list[tuple[str, str]], width: int) -> bool:
    """Would Textual's one-line footer show every key? Each key, the palette's at the
    right too, takes `` KEY DESC `` (three cells besides its words), but the last
    key's trailing blank may lie under the palette's (tests/test_ui_keys.py checks
    it against Textual's footer)."""
    used = sum(len(k) + len(d) + 3 for k, d in pairs) - 1
    return used <= width


def wrap_keys_class(screen, width: int) -> None:
    """Switch ``screen`` between the footer and the wrapped key bar for ``width``."""
    bindings = [b for b in getattr(type(screen), "BINDINGS", ())]
    screen.set_class(not footer_fits(key_phrases(screen.app, bindings), width), "-wrapkeys")


class KeyBar(LinesWidget):
    """The screen's keys, wrapped (shown in the compact layout instead of the footer)."""

    def __init__(self, bindings: list[Binding], **kwargs) -> None:
        super().__init__(**kwargs)
        self.bindings = bindings

    def build(self, width: int, height: int) -> list[Line]:
        app = self.app if self.is_attached else None
        pairs = key_phrases(app, self.bindings)
        if any(b.action == "app.help" for b in self.bindings):
            pairs.remove(PALETTE)  # ? lists every key, the palette's too: a row saved at 80x24
        return draw_keys(pairs, width)

    def get_content_height(self, container, viewport, width: int) -> int:
        return len(self.build(width, 0))
