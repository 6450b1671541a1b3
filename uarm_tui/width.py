"""How wide a headless line may be, and messages folded to that width.

A terminal that is 80 columns wide breaks a longer line wherever column 80 falls,
inside a word or a path (``saved_tables/cc.np`` / ``z``), and a table squeezed into
it cuts its cells (``1,484 [1,017, 3,18…``). So every headless command asks here
for its width: ``COLUMNS`` when it is set (a user's choice, or a test's), else the
terminal's when the stream is one. A file or a pipe without ``COLUMNS`` has no
width: a message stays one line there (for grep and for the tests that read it),
and a table is laid out up to ``UNBOUNDED`` columns.

Messages fold at spaces, and a path longer than a line also after a ``/``; never
inside a word or a number. A word longer than the whole width stays whole.
"""

from __future__ import annotations

import os
import sys
from typing import TextIO

UNBOUNDED = 160  # a table's width in a file or a pipe without COLUMNS
INDENT = 2  # continuation lines of a folded message
NARROW = 24  # below this, continuation lines get no indent (it would leave too little room)


def columns(stream: TextIO | None = None) -> int | None:
    """The width to fit ``stream`` (stdout by default): ``COLUMNS``, else its terminal's, else ``None``."""
    env = os.environ.get("COLUMNS", "")
    if env.isdigit() and int(env) > 0:
        return int(env)
    stream = sys.stdout if stream is None else stream
    try:
        if stream.isatty():
            return os.get_terminal_size(stream.fileno()).columns or None
    except (AttributeError, OSError, ValueError):  # a StringIO, a closed or detached stream
        pass
    return None


def table_width(stream: TextIO | None = None) -> int:
    """The width a table may take on ``stream``."""
    return columns(stream) or UNBOUNDED


def wrap(text: str, width: int | None, indent: int = INDENT) -> str:
    """``text`` folded to ``width`` columns, each of its lines on its own; ``None``: unchanged."""
    if width is None:
        return text
    return "\n".join(_fold(line, width, indent if width >= NARROW else 0) for line in text.split("\n"))


def say(text: str, file: TextIO | None = None, *, flush: bool = False, indent: int = INDENT) -> None:
    """Print a message folded to the width of ``file`` (stdout by default)."""
    stream = sys.stdout if file is None else file
    print(wrap(text, columns(stream), indent), file=stream, flush=flush)


def _pieces(word: str, room: int) -> list[str]:
    """A word that does not fit ``room``: cut after each ``/`` (a path), else left whole."""
    if len(word) <= room or "/" not in word.rstrip("/"):
        return [word]
    parts = [p + "/" for p in word.split("/")]
    parts[-1] = parts[-1][:-1]
    return [p for p in parts if p]


def _fold(line: str, width: int, indent: int) -> str:
    if len(line) <= width:
        return line
    lead = len(line) - len(line.lstrip(" "))  # a line's own indent is kept, and continued
    pad = " " * (lead + indent)
    out: list[str] = []
    current = line[:lead]
    fresh = True  # nothing but the indent on the current line yet
    for word in line[lead:].split(" "):
        if word == "":
            continue
        joiner = "" if fresh else " "
        if len(current) + len(joiner) + len(word) <= width:
            current += joiner + word
            fresh = False
            continue
        pieces = _pieces(word, width - len(pad))
        for i, piece in enumerate(pieces):
            joiner = "" if fresh or i > 0 else " "
            if not fresh and len(current) + len(joiner) + len(piece) > width:
                out.append(current)
                current, fresh, joiner = pad, True, ""
            current += joiner + piece
            fresh = False
    out.append(current)
    return "\n".join(out)


def two_column_rows(rows: list[tuple[str, str]], width: int) -> list[tuple[str, str]]:
    """The rows of a boxed label/value table, each value pre-folded to the room the box leaves it
    (``width`` less the labels and 7 columns of borders and padding): rich would cut a path it
    cannot fit with an ellipsis, where this breaks it after a ``/``."""
    room = max(width - max((len(label) for label, _ in rows), default=0) - 7, 1)
    return [(label, wrap(value, room, indent=0)) for label, value in rows]
