"""uarm_tui/bounded_read.py: the one line-capped reader of the episode CSV and of replays."""

from __future__ import annotations

import io

import pytest

from uarm_tui.bounded_read import LineTooLong, TooLarge, capped_lines


def test_lines_are_numbered_and_kept_whole():
    assert list(capped_lines(io.StringIO("ab\ncd\ne"), 3, start=2)) == [(2, "ab\n"), (3, "cd\n"), (4, "e")]


def test_a_long_line_is_refused_by_number_without_reading_it_all():
    handle = io.BytesIO(b"ok\n" + b"x" * 10_000 + b"\n")
    lines = capped_lines(handle, 8)
    assert next(lines) == (1, b"ok\n")
    with pytest.raises(LineTooLong) as caught:
        next(lines)
    assert caught.value.number == 2 and handle.tell() == 3 + 9  # read one character past the limit, no more


def test_the_total_is_bounded():
    with pytest.raises(TooLarge) as caught:
        list(capped_lines(io.BytesIO(b"abc\n" * 10), 8, max_total=10))
    assert caught.value.number == 3
