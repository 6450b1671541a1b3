"""Test-only fault injection: pause points that let a test strike at a known moment.

Every hook is off unless its environment variable is set, and costs one lookup
when off. They exist so the reliability tests can kill or interrupt a real
process in the middle of a save or after a given training episode:

* ``UARM_TUI_PAUSE_IN_SAVE=<suffix>|*``: a save pauses after writing half of a
  file whose name ends so; ``commit:<suffix>|commit:*`` pauses just before its
  ``os.replace`` instead.
* ``UARM_TUI_PAUSE_AT_EPISODE=N``: ``train`` waits after episode N (until
  Ctrl-C or the timeout).
* ``UARM_TUI_PAUSE_AT_START=1``: the command line waits while its parser is
  being built (the first tenth of a second of every command).
* ``UARM_TUI_PAUSE_MARKER``: a file written when a pause begins (with the
  target's path), so the test knows when to strike.
* ``UARM_TUI_PAUSE_SECONDS``: the longest pause (default 30).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Callable

PAUSE_IN_SAVE_ENV = "UARM_TUI_PAUSE_IN_SAVE"
PAUSE_AT_EPISODE_ENV = "UARM_TUI_PAUSE_AT_EPISODE"
PAUSE_AT_START_ENV = "UARM_TUI_PAUSE_AT_START"
PAUSE_MARKER_ENV = "UARM_TUI_PAUSE_MARKER"
PAUSE_SECONDS_ENV = "UARM_TUI_PAUSE_SECONDS"
COMMIT_STAGE = "commit:"


def _mark(text: str) -> None:
    marker = os.environ.get(PAUSE_MARKER_ENV)
    if marker:
        Path(marker).write_text(text)


def _longest() -> float:
    return float(os.environ.get(PAUSE_SECONDS_ENV, "30"))


def save_pause_wanted(target: Path, stage: str) -> bool:
    """Should a save of ``target`` pause at ``stage`` ("write" or "commit")?"""
    wanted = os.environ.get(PAUSE_IN_SAVE_ENV)
    if not wanted:
        return False
    if stage == "commit":
        if not wanted.startswith(COMMIT_STAGE):
            return False
        wanted = wanted[len(COMMIT_STAGE):]
    elif wanted.startswith(COMMIT_STAGE):
        return False
    return wanted == "*" or target.name.endswith(wanted)


def pause_in_save(target: Path, stage: str = "write") -> None:
    if save_pause_wanted(target, stage):
        _mark(str(target))
        time.sleep(_longest())


def pause_episode() -> int | None:
    """The training episode after which ``train`` should pause, if any."""
    value = os.environ.get(PAUSE_AT_EPISODE_ENV, "")
    return int(value) if value.isdigit() else None


def pause_after_episode(released: Callable[[], bool]) -> None:
    """Wait until ``released()`` (Ctrl-C was pressed) or the longest pause."""
    _mark("paused")
    deadline = time.monotonic() + _longest()
    while not released() and time.monotonic() < deadline:
        time.sleep(0.01)


def pause_at_start() -> None:
    """Wait (marked ``start``) if ``UARM_TUI_PAUSE_AT_START`` is set: a test's moment
    to press Ctrl-C before any command has begun."""
    if os.environ.get(PAUSE_AT_START_ENV):
        _mark("start")
        time.sleep(_longest())
