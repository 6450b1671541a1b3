"""Numbers as people read them: one style on screen, in messages and in printed output.

Counts get thousands separators (``10,246``); values are rounded to six
significant digits, so float noise never reaches a person (``5.944``, not
``5.943999999999999``); rewards and returns carry their sign (``+12``).
Shared by the dashboard (its worker formats captions and notices) and the commands,
and by ``--json`` output (:func:`for_json`), so a person reading JSON sees
``1.54105``, not ``1.5410499999999998``.
"""

from __future__ import annotations

SIGNIFICANT = 6


def count(n: int | None) -> str:
    """``10,246``; ``-`` for nothing yet."""
    return "-" if n is None else f"{n:,}"


def value(v: float) -> str:
    """``5.944``, ``-0.28``, ``12``, ``1,234.5``: six significant digits, no exponent for large values."""
    s = f"{float(v):,.{SIGNIFICANT}g}"
    if "e" in s and abs(v) >= 1:
        s = f"{float(v):,.0f}"
    return "0" if s in ("-0", "-0.0") else s


def signed(v: float) -> str:
    """``+12``, ``-0.28``, ``0``."""
    s = value(v)
    return s if s == "0" or s.startswith("-") else "+" + s


def seconds(v: float) -> str:
    """``0.4 s``."""
    return f"{value(v)} s"


def percent(fraction: float) -> str:
    """``15.3%`` of a fraction in [0, 1]; one decimal, as the Learning panel and the charts show it."""
    return f"{100 * float(fraction):.1f}%"


def degrees(v: float) -> str:
    """``+3°``, ``-12°``, ``0°`` (never ``-0°``): whole degrees with their sign."""
    s = f"{float(v):+.0f}"
    return ("0" if s in ("+0", "-0") else s) + "°"


def duration(v: float) -> str:
    """``4.2 s``, ``42 s``, ``4 min 05 s``, ``2 h 03 min``: a time left or taken, readable at a glance."""
    v = max(float(v), 0.0)
    if v < 10:
        return f"{v:.1f} s"
    whole = round(v)
    if whole < 60:
        return f"{whole} s"
    if whole < 3600:
        return f"{whole // 60} min {whole % 60:02d} s"
    return f"{whole // 3600:,} h {whole % 3600 // 60:02d} min"


def per_second(v: float, unit: str) -> str:
    """``1 episode/s``, ``2.5 episodes/s``, ``12,345 steps/s``: three significant digits below 100."""
    rounded = float(f"{float(v):.3g}") if abs(v) < 100 else float(round(v))
    shown = f"{rounded:,.0f}" if rounded == int(rounded) else value(rounded)
    return f"{shown} {unit if rounded == 1 else plural_word(unit)}/s"


def people(v: float) -> float | int:
    """A float as a person reads it, still a number: six significant digits, ``-0.0`` as ``0``."""
    r = float(f"{float(v):.{SIGNIFICANT}g}")
    return 0 if r == 0 else r


def for_json(obj: object) -> object:
    """``obj`` with every float rounded by :func:`people` (dicts, lists and tuples walked); the rest as it is."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return people(obj) if obj == obj and abs(obj) != float("inf") else obj
    if isinstance(obj, dict):
        return {k: for_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [for_json(v) for v in obj]
    return obj


def plural(n: int, word: str) -> str:
    """``1 step``, ``5 steps``, ``10,246 steps``, ``384 successes``."""
    return f"{n:,} {word}" if n == 1 else f"{n:,} {plural_word(word)}"


def plural_word(word: str) -> str:
    """``steps``, ``successes``."""
    return word + ("es" if word.endswith(("s", "x", "ch", "sh")) else "s")


def words(identifier: str) -> str:
    """An identifier as people read it: ``first_grasp`` -> ``first grasp`` (rule names, places)."""
    return identifier.replace("_", " ")
