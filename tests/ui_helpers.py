"""Helpers for the dashboard tests: read the screen as text, wait for a condition."""

from __future__ import annotations

import asyncio
import io
import time
from typing import Callable

from rich.console import Console


def screen_text(app) -> str:
    """The current screen as plain text (what a user would read)."""
    width, height = app.size
    console = Console(width=width, height=height, file=io.StringIO(), force_terminal=True, record=True, legacy_windows=False)
    console.print(app.screen._compositor.render_update(full=True, screen_stack=app._background_screens))
    return console.export_text()


async def wait_for(pilot, condition: Callable[[], bool], timeout: float = 20.0, what: str = "condition") -> None:
    """Let the app run until ``condition()`` holds (never a fixed sleep that could be too short)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.02)
    await pilot.pause(0.15)  # one redraw tick of the screen's timer


def run_async(test):
    """Run an ``async def`` test with asyncio (no pytest plugin needed); fixtures still work."""
    import functools

    @functools.wraps(test)
    def wrapper(*args, **kwargs):
        return asyncio.run(test(*args, **kwargs))

    return wrapper
