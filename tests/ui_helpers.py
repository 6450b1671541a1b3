"""Helpers for the dashboard tests: read the screen as text, wait for a condition."""

from __future__ import annotations

import asyncio
import functools
import html
import re
import sys
import threading
import time
from typing import Any, Callable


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


POLL = 0.005  # s between two looks at a condition (a look is cheap; the app runs in between)
DRAINS = 20  # rounds of handling what is queued, at most, before the screen counts as settled


async def wait_for(pilot, condition: Callable[[], bool], timeout: float = 60.0, what: str = "condition") -> None:
    """Let the app run until ``condition()`` holds, then until what it leads to is on the screen
    (:func:`settle`). Never a fixed sleep that could be too short; the timeout is a liveness bound
    only, generous for a CI machine whose other worker runs a local Ray."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(POLL)
    await settle(pilot, deadline=max(deadline, time.monotonic() + 30.0), what=what)


async def settle(pilot, deadline: float | None = None, what: str = "the screen") -> None:
    """Until the app has shown all it was sent, a fixed pause's work done by conditions:

    1. the screen's session, unless it is training (running), has done the steps and commands
       queued and its worker thread waits for work (so whatever that worker posts is posted);
    2. every message queued for the app and the screen's widgets is handled;
    3. every panel the screen's timer redraws (a stale live panel, a dirty race) has been
       redrawn by that timer, or one tick of it has passed (a heavy panel at full speed waits
       for a later tick, as it would for the user);
    4. the layout and repaint that asks for are done (``Pilot.pause(0)`` runs the screen's update).
    """
    deadline = time.monotonic() + 30.0 if deadline is None else deadline

    def check() -> None:
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for the screen to settle after {what}")

    app = pilot.app
    await _drain(pilot, check)  # first what was sent (a key may change the screen, or queue work)
    if not app.is_running or not app.screen_stack:  # it has quit: nothing is shown any more
        return
    session = getattr(app.screen, "session", None)
    if session is not None and not getattr(session, "running", False):
        while _working(session) or worker_waits(session) is False:
            if getattr(session, "running", False):
                break  # training (re)started: its worker never rests
            check()
            await asyncio.sleep(POLL)
    await _drain(pilot, check)
    if not app.is_running or not app.screen_stack:
        return
    screen = app.screen
    ticks, since = _ticks(screen), time.monotonic()
    while _stale(screen) and not _ticked(screen, ticks, since):
        check()
        await asyncio.sleep(POLL)
    await _drain(pilot, check)


async def press(pilot, *keys: str) -> None:
    """Press ``keys`` one after the other, each then settled (:func:`settle`): ``Pilot.press``
    without its waits for the process's CPU to look idle (up to a second each while training
    runs on the worker thread). The key events are made as ``App._press_keys`` makes them."""
    import unicodedata

    from textual import events
    from textual.keys import REPLACED_KEYS, _character_to_key, _get_unicode_name_from_key

    app = pilot.app
    for key in keys:
        if len(key) == 1 and not key.isalnum():
            key = _character_to_key(key)
        original = REPLACED_KEYS.get(key, key)
        try:
            char = unicodedata.lookup(_get_unicode_name_from_key(original))
        except KeyError:
            char = key if len(key) == 1 else None
        event = events.Key(key, char)
        event.set_sender(app)
        app.post_message(event)
        await settle(pilot, what=f"the key {key}")


def _working(session: Any) -> bool:
    """Has the session's worker been given finite work it has not finished taking on
    (steps or commands queued)? Training (``running``) is never finished: not waited for."""
    return bool(getattr(session, "busy", False))


def worker_waits(session: Any) -> bool | None:
    """Is the thread serving ``session`` blocked until it is given work: in ``Condition.wait``
    without a timeout (a paced move's sleep has one), called by one of the session's own
    methods? None: no thread is in the session's code (no worker, or it has ended)."""
    files = _code_files(type(session))
    serving = False
    main = threading.main_thread().ident
    for ident, top in sys._current_frames().items():
        if ident == main:  # the event loop: it is here, asking
            continue
        if top.f_code is threading.Condition.wait.__code__ and top.f_locals.get("timeout") is None:
            caller = top.f_back
            if caller is not None and caller.f_code.co_filename in files and caller.f_locals.get("self") is session:
                return True
        frame = top
        while frame is not None and not serving:
            serving = frame.f_code.co_filename in files and frame.f_locals.get("self") is session
            frame = frame.f_back
    return False if serving else None


@functools.lru_cache(maxsize=None)
def _code_files(cls: type) -> frozenset[str]:
    """The source files of ``cls`` and its bases: where a frame running its methods is."""
    import inspect

    files = set()
    for base in cls.__mro__:
        try:
            files.add(inspect.getfile(base))
        except TypeError:  # built in (object)
            pass
    return frozenset(files)


def _panels(screen) -> tuple:
    return tuple(getattr(screen, "panels", ()))


def _stale(screen) -> bool:
    """Is something on ``screen`` waiting for its redraw timer?"""
    return any(getattr(p, "stale", False) for p in _panels(screen)) or bool(getattr(screen, "_dirty", False))


def _ticks(screen) -> int | None:
    """How many times the screen's redraw timer has ticked its panels (None: no count kept)."""
    panels = _panels(screen)
    return getattr(panels[0], "_ticks", None) if panels else None


TICK = 0.1  # s: the period of the screens' redraw timers (1 / UI_HZ)


def _ticked(screen, ticks: int | None, since: float) -> bool:
    """Has the screen's redraw timer ticked since ``ticks`` were counted at ``since``? A screen
    that keeps no count (the race: it only clears its dirty mark) is given two periods."""
    return _ticks(screen) != ticks if ticks is not None else time.monotonic() - since > 2 * TICK


def _pending(app) -> bool:
    """Has the app or the current screen's tree queued work: messages, or a layout, repaint
    or callbacks after the refresh?"""
    if not app.is_running or not app.screen_stack:
        return False
    screen = app.screen
    if screen._layout_required or screen._repaint_required or screen._scroll_required or screen._dirty_widgets or screen._callbacks:
        return True
    return any(not pump._message_queue.empty() for pump in (app, *screen.walk_children(with_self=True)))


async def _drain(pilot, check: Callable[[], None]) -> None:
    """Messages handled and the screen updated, until nothing more is queued."""
    for _ in range(DRAINS):  # a running worker keeps posting: then the screen is as settled as it gets
        check()
        await asyncio.sleep(0)  # messages other threads posted (call_soon_threadsafe) reach their queues
        if not pilot.app.is_running or not pilot.app.screen_stack:
            return
        await pilot.pause(0)
        if not _pending(pilot.app):
            return


def run_async(test):
    """Run an ``async def`` test with asyncio (no pytest plugin needed); fixtures still work."""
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
