"""What the dashboard's worker-driven sessions share: settings the UI thread changes
under a condition the worker waits on. No textual import."""

from __future__ import annotations

import threading
from typing import Any


class Commanded:
    """``_set(**changes)`` from the UI thread: applied under ``_cond``, then the waiting
    worker is woken (it never blocks the UI thread)."""

    def __init__(self) -> None:
        self._cond = threading.Condition()

    def _set(self, **changes: Any) -> None:
        with self._cond:
            for k, v in changes.items():
                setattr(self, k, v)
            self._cond.notify_all()
