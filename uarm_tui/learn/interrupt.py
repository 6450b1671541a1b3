"""Ctrl-C (or SIGTERM) during a training run: finish the current episode, save, then exit 130.

SIGTERM is what ``kill``, a closing terminal's job control or a scheduler sends:
without a handler it would end the run at once and lose every episode since it
started, so it is taken as a first Ctrl-C. A second Ctrl-C (or SIGTERM)
interrupts at once: temporary files are removed and the files
already saved stay as they were. Only inside :meth:`SigintLatch.deferred` (the
few renames that commit the CSV, the log and the table together) is it held
back until the renames are done, so the three never disagree.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from typing import Any, Iterator

PRESSED_TEXT = "uarm-tui: Ctrl-C: stopping after this episode and saving (Ctrl-C again quits at once, saving nothing)"
TERMINATED_TEXT = "uarm-tui: SIGTERM: stopping after this episode and saving (another quits at once, saving nothing)"


class SigintLatch:
    """Installs itself as the SIGINT and SIGTERM handler while entered (main thread
    only; elsewhere it is a flag nobody sets, and ``pressed`` stays False).
    ``pressed_text`` is what the first Ctrl-C prints (unless ``quiet``)."""

    pressed_text = PRESSED_TEXT

    def __init__(self, quiet: bool = False) -> None:
        self.pressed = False
        self.quiet = quiet
        self._deferring = False
        self._pending = False
        self._old: Any = None
        self._old_term: Any = None

    def __enter__(self) -> "SigintLatch":
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handle)
            self._old_term = signal.signal(signal.SIGTERM, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if not self.pressed:
            self.pressed = True
            if not self.quiet:
                from uarm_tui.width import say

                say(TERMINATED_TEXT if signum == signal.SIGTERM else self.pressed_text, sys.stderr, flush=True)
            return
        if self._deferring:
            self._pending = True
            return
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        """Hold a second Ctrl-C back (see :meth:`raise_if_pending`)."""
        self._deferring = True
        try:
            yield
        finally:
            self._deferring = False

    def raise_if_pending(self) -> None:
        if self._pending:
            self._pending = False
            raise KeyboardInterrupt

    def __exit__(self, *exc: Any) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            signal.signal(signal.SIGTERM, self._old_term)
            self._old = self._old_term = None
