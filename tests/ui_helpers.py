"""Helpers for the dashboard tests: read the screen as text, wait for a condition."""

from __future__ import annotations

import asyncio
import html
import re
import time
from typing import Callable


_TEXT = re.compile(r'<text class="[^"]*" x="([0-9.]+)" y="[^"]*" textLength="[^"]*" clip-path="url\(#[\w-]*-line-(\d+)\)">([^<]*)</text>')
CELL = 12.2  # Rich's SVG export: pixels per terminal cell


def screen_text(app) -> str:
    """The current screen as plain text (what a user would read), read back from
    Textual's public SVG screenshot (``App.export_screenshot``): every run of text
    is placed at its cell."""
    width, height = app.size
    rows = [[" "] * width for _ in range(height)]
    for x, line, text in _TEXT.findall(app.export_screenshot()):
        row, col = int(line), round(float(x) / CELL)
        for i, ch in enumerate(html.unescape(text).replace("\xa0", " ")):
            if 0 <= row < height and 0 <= col + i < width:
                rows[row][col + i] = ch
    return "\n".join("".join(r).rstrip() for r in rows)


async def wait_for(pilot, condition: Callable[[], bool], timeout: float = 60.0, what: str = "condition") -> None:
    """Let the app run until ``condition()`` holds (never a fixed sleep that could be too short; the
    timeout is a liveness bound only, generous for a CI machine whose other worker runs a local Ray)."""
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


def save_trained(directory, trainer, csv_results=None):
    """Save a headless run's table as the dashboard would (new name, the run's
    manifest, CSV and log); ``csv_results`` fill the CSV (default: none)."""
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.learn.session_history import SessionHistory
    from uarm_tui.ui.models.table_files import save_new_table

    run = TrainingRun(trainer.env, RunState(
        trainer.learn, trainer.seed, trainer.learner.name, values=trainer.values, progress=trainer.progress,
        stop_reason=trainer.stop_reason,
    ))
    files = SessionHistory()
    for r in csv_results or ():
        files.on_episode(run, r)
    return save_new_table(directory, run, files)
