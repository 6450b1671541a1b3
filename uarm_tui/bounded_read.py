"""Reading a user's text file line by line without unbounded allocation.

``readline()`` with no limit would read a damaged file's one endless line into
memory whole. Every reader of a line-based file (the episode CSV, replays) goes
through :func:`capped_lines`, which reads each line with a length limit and,
optionally, bounds the total, and says which line broke the limit; the caller
turns that into its own one-line message naming the file.
"""

from __future__ import annotations

from typing import IO, AnyStr, Iterator


class LineTooLong(Exception):
    """Line ``number`` is longer than the limit (the rest of it was never read)."""

    def __init__(self, number: int) -> None:
        super().__init__(f"line {number} too long")
        self.number = number


class TooLarge(Exception):
    """The lines up to ``number`` add up to more than the total allowed."""

    def __init__(self, number: int) -> None:
        super().__init__(f"too large at line {number}")
        self.number = number


def capped_lines(handle: IO[AnyStr], max_line: int, max_total: int | None = None, start: int = 1) -> Iterator[tuple[int, AnyStr]]:
    """``(number, line)`` for each line of ``handle`` (text or bytes, the newline kept),
    numbered from ``start``; a line longer than ``max_line`` (newline included) raises
    :class:`LineTooLong`, a total past ``max_total`` :class:`TooLarge`."""
    number, total = start - 1, 0
    while True:
        line = handle.readline(max_line + 1)
        if not line:
            return
        number += 1
        total += len(line)
        if len(line) > max_line:
            raise LineTooLong(number)
        if max_total is not None and total > max_total:
            raise TooLarge(number)
        yield number, line
