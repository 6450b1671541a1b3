"""One live status line on stderr, shared by ``train``, ``solve`` and ``sweep``.

rich's ``Progress`` gives every column a share of the width and cuts each one
short on a narrow terminal (``ETA `` with no value, ``936…``). This line is
built for the width it gets instead: its fields are joined in order, and when
they do not fit, the least important ones are dropped first, so done/total,
the bar and the time left stay readable down to 60 columns. Shown only when
enabled (stderr a terminal, and not ``--json``/``--quiet``); otherwise every
call is a no-op, so a log or a pipe gets no escape codes.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable, Sequence

from uarm_tui.numbers import count, duration

BAR_MIN, BAR_MAX = 8, 30  # bar width in cells; below BAR_MIN the bar is dropped
REFRESH_PER_SECOND = 8


@dataclasses.dataclass(frozen=True)
class Field:
    """One piece of the line: its text now, and how much it matters (highest kept longest)."""

    text: str
    priority: int


@dataclasses.dataclass(frozen=True)
class Status:
    """What the line shows at one moment: ``done`` of ``total`` (``None``: unknown, no bar)
    and the fields in display order; the bar goes after the first field."""

    done: int
    total: int | None
    fields: Sequence[Field]
    bar_priority: int = 50


def eta(done: int, total: int | None, elapsed: float) -> str:
    """``ETA 1 min 05 s`` from the mean pace so far; ``ETA -`` before the first unit."""
    if total is None or done <= 0:
        return "ETA -"
    return "ETA " + duration(elapsed / done * max(total - done, 0))


def progress_count(done: int, total: int | None, unit: str) -> str:
    """``1,185/10,000 episodes``; ``12 layouts`` when the total is unknown."""
    return f"{count(done)} {unit}" if total is None else f"{count(done)}/{count(total)} {unit}"


def fit_line(status: Status, width: int) -> list[tuple[str, str]]:
    """The pieces of the line (text, style) that fit in ``width`` cells: least important
    fields dropped first, the bar as wide as what is left allows (at most ``BAR_MAX``)."""
    fields = list(status.fields)
    has_bar = status.total is not None
    while True:
        used = sum(len(f.text) for f in fields) + max(len(fields) - 1, 0)
        if has_bar and used + 1 + BAR_MIN <= width:
            break
        if not has_bar and used <= width:
            break
        candidates = [(f.priority, i) for i, f in enumerate(fields)]
        if has_bar:
            candidates.append((status.bar_priority, -1))
        if len(candidates) <= 1:
            break
        _, drop = min(candidates)
        if drop == -1:
            has_bar = False
        else:
            del fields[drop]
    pieces: list[tuple[str, str]] = []
    for i, f in enumerate(fields):
        if i:
            pieces.append((" ", ""))
        pieces.append((f.text, ""))
        if i == 0 and has_bar:
            bar_width = min(BAR_MAX, width - used - 1)
            pieces.append((" ", ""))
            pieces.extend(bar(status.done, status.total or 1, bar_width))
    return pieces


def bar(done: int, total: int, width: int) -> list[tuple[str, str]]:
    """A bar of ``width`` cells, as rich draws one: ``━━━━╸`` done, dim ``━`` to go."""
    halves = int(2 * width * min(max(done / total, 0.0), 1.0)) if total > 0 else 0
    full, half = divmod(halves, 2)
    rest = width - full - half
    return [("━" * full + "╸" * half, "magenta"), ("━" * rest, "bright_black")]


class _Line:
    """The renderable the live display redraws: the status of ``source()`` at the console's width."""

    def __init__(self, source: Callable[[], Status]) -> None:
        self.source = source

    def __rich_console__(self, console: Any, options: Any) -> Any:
        from rich.text import Text

        text = Text(no_wrap=True, overflow="crop")
        for piece, style in fit_line(self.source(), options.max_width):
            text.append(piece, style=style or None)
        yield text


class StatusLine:
    """``with StatusLine(enabled, source): ...``: redrawn a few times a second from
    ``source()``, the current :class:`Status`. ``console`` defaults to stderr."""

    def __init__(self, enabled: bool, source: Callable[[], Status], *, transient: bool = False, console: Any = None) -> None:
        self.enabled = enabled
        self.source = source
        self.transient = transient
        self.console = console
        self.live: Any = None
        self.started = time.perf_counter()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def renderable(self) -> _Line:
        return _Line(self.source)

    def __enter__(self) -> "StatusLine":
        self.started = time.perf_counter()
        if not self.enabled:
            return self
        from rich.console import Console
        from rich.live import Live

        self.live = Live(
            self.renderable(), console=self.console or Console(stderr=True), transient=self.transient,
            refresh_per_second=REFRESH_PER_SECOND,
        )
        self.live.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.live is not None:
            self.live.refresh()  # the final state, not the one of the last timed redraw
            self.live.__exit__(*exc)
            self.live = None
