"""How a number is written in the G-code, and what the firmware reads back from it.

Everything the arm is checked against (the reach, the feed rate) must be what
it is sent, not the unrounded value it was computed from: a target the check
accepts at 170.004 mm is sent as ``170``, and ``F0.004`` is sent as ``F0``.
"""

from __future__ import annotations


def mm(value: float) -> str:
    """A coordinate (or feed rate) for the firmware: at most two decimals, no trailing zeros, never ``-0``."""
    text = f"{value:.2f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def as_sent(value: float) -> float:
    """The value the G-code carries for ``value`` (rounded to two decimals, as :func:`mm` writes it)."""
    return float(mm(value))
