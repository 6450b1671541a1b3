"""Strict field readers for one JSON object of a replay file.

Every problem becomes a :class:`~uarm_tui.errors.UarmError` reading
``FILE: line N: problem``, so a hand-edited or damaged replay is refused with
the exact place to look, never half-loaded.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, NoReturn

from uarm_tui.errors import UarmError
from uarm_tui.settings import format_bound

MAX_TEXT = 200  # longest string field (labels, versions, dates)
MAX_COORD = 1_000.0  # metres: far outside any scene, refuses absurd positions
Point = tuple[float, float, float]


def line_error(path: Path, line: int, problem: str) -> UarmError:
    return UarmError(f"line {line}: {problem}", path)


class Fields:
    """Typed access to the fields of one JSON object; unknown fields are errors."""

    def __init__(self, obj: Any, path: Path, line: int, what: str, prefix: str = "") -> None:
        self.path = path
        self.line = line
        self.prefix = prefix
        if not isinstance(obj, dict):
            self.fail(f"{what} must be a JSON object, got {_show(obj)}")
        self.obj: dict[str, Any] = obj

    def fail(self, problem: str) -> NoReturn:
        raise line_error(self.path, self.line, problem)

    def name(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def only(self, keys: Iterable[str]) -> None:
        """Refuse fields this version of the format does not define."""
        unknown = sorted(set(self.obj) - set(keys))
        if unknown:
            self.fail(f"unknown field {self.name(unknown[0])!r}")

    def raw(self, key: str) -> Any:
        if key not in self.obj:
            self.fail(f"missing field {self.name(key)!r}")
        return self.obj[key]

    def sub(self, key: str, what: str) -> "Fields":
        return Fields(self.raw(key), self.path, self.line, f"{self.name(key)} ({what})", prefix=f"{self.name(key)}.")

    def integer(self, key: str, lo: int | None = None, hi: int | None = None) -> int:
        v = self.raw(key)
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(f"{self.name(key)} must be an integer, got {_show(v)}")
        self._range(key, v, lo, hi)
        return v

    def number(self, key: str, lo: float | None = None, hi: float | None = None) -> float:
        return self._number(self.name(key), self.raw(key), lo, hi)

    def boolean(self, key: str) -> bool:
        v = self.raw(key)
        if not isinstance(v, bool):
            self.fail(f"{self.name(key)} must be true or false, got {_show(v)}")
        return v

    def text(self, key: str, choices: Iterable[str] | None = None, nullable: bool = False) -> str | None:
        v = self.raw(key)
        if v is None and nullable:
            return None
        if not isinstance(v, str) or not v or len(v) > MAX_TEXT:
            self.fail(f"{self.name(key)} must be a non-empty string of at most {MAX_TEXT} characters, got {_show(v)}")
        if choices is not None:
            allowed = tuple(choices)
            if v not in allowed:
                self.fail(f"{self.name(key)} must be one of {', '.join(allowed)}; got {v!r}")
        return v

    def mapping(self, key: str) -> dict[str, Any]:
        v = self.raw(key)
        if not isinstance(v, dict):
            self.fail(f"{self.name(key)} must be a JSON object, got {_show(v)}")
        return v

    def numbers(self, key: str, length: int, limit: float | None = None) -> tuple[float, ...]:
        return self._numbers(self.name(key), self.raw(key), length, limit)

    def point(self, key: str, nullable: bool = False) -> Point | None:
        v = self.raw(key)
        if v is None and nullable:
            return None
        return self._numbers(self.name(key), v, 3, MAX_COORD)  # type: ignore[return-value]

    def points(self, key: str, most: int) -> tuple[Point, ...]:
        v = self.raw(key)
        if not isinstance(v, list) or len(v) > most:
            self.fail(f"{self.name(key)} must be a list of at most {most} points, got {_show(v)}")
        return tuple(self._numbers(f"{self.name(key)}[{i}]", p, 3, MAX_COORD) for i, p in enumerate(v))  # type: ignore[misc]

    # --- helpers ------------------------------------------------------------------
    def _range(self, key: str, v: float, lo: float | None, hi: float | None) -> None:
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            self.fail(f"{self.name(key)} must be in {_interval(lo, hi)}, got {v!r}")

    def _number(self, name: str, v: Any, lo: float | None, hi: float | None) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(f"{name} must be a number, got {_show(v)}")
        try:
            f = float(v)
        except OverflowError:
            self.fail(f"{name} is too large, got {_show(v)}")
        if not math.isfinite(f):
            self.fail(f"{name} must be finite, got {_show(v)}")
        if (lo is not None and f < lo) or (hi is not None and f > hi):
            self.fail(f"{name} must be in {_interval(lo, hi)}, got {f!r}")
        return f

    def _numbers(self, name: str, v: Any, length: int, limit: float | None) -> tuple[float, ...]:
        if not isinstance(v, list) or len(v) != length:
            self.fail(f"{name} must be a list of {length} numbers, got {_show(v)}")
        if all(type(x) is float for x in v):  # the common case, checked in bulk
            total = sum(map(abs, v))
            if math.isfinite(total) and (limit is None or max(map(abs, v), default=0.0) <= limit):
                return tuple(v)
        lo = None if limit is None else -limit
        return tuple(self._number(f"{name}[{i}]", x, lo, limit) for i, x in enumerate(v))


def _interval(lo: float | None, hi: float | None) -> str:
    """``[0, 1000000000000]``: bounds written as the settings write them (no ``1e+12``)."""
    return f"[{'-inf' if lo is None else format_bound(lo)}, {'inf' if hi is None else format_bound(hi)}]"


def _show(v: Any, most: int = 40) -> str:
    """A short rendering of a bad value for an error message."""
    if isinstance(v, list):
        return f"a list of {len(v)} items"
    if isinstance(v, dict):
        return "a JSON object"
    s = repr(v)
    return s if len(s) <= most else s[: most - 3] + "..."
