"""The figures of ``test --layouts``: rates, the Wilson interval, actions against the optimum, the worst layouts.

A success rate over a few hundred layouts is an estimate; the Wilson score
interval says how far it may be from the policy's true rate (it stays inside
[0, 1] and is honest at 0 % and 100 %, where the normal approximation is not).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

WORST_SHOWN = 5
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile: a two-sided 95 % interval


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of ``successes`` out of ``n`` trials (Wilson 1927)."""
    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n >= 1, got {successes} of {n}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)  # exact ends: no float dust at 0 % and 100 %
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


@dataclasses.dataclass(frozen=True)
class LayoutsSummary:
    """What the report says of a list of ``LayoutResult``s (one greedy episode each)."""

    n: int
    successes: int
    optimal: int
    interval: tuple[float, float]  # 95 % Wilson interval of the success rate
    mean_extra: float | None  # extra actions over each success's optimum, on average
    mean_ratio: float | None  # actions / optimum's actions, averaged over the successes
    total_ratio: float | None  # all successes' actions / their optima's actions

    @classmethod
    def of(cls, results: Sequence[Any]) -> LayoutsSummary:
        wins = [r for r in results if r.result.success]
        actions = [r.result.actions for r in wins]
        least = [r.optimum.least_actions for r in wins]
        k = len(wins)
        return cls(
            len(results), k, sum(r.optimal for r in results), wilson_interval(k, len(results)),
            sum(a - b for a, b in zip(actions, least)) / k if k else None,
            sum(a / b for a, b in zip(actions, least)) / k if k else None,
            sum(actions) / sum(least) if k else None,
        )

    @property
    def success_rate(self) -> float:
        return self.successes / self.n

    @property
    def optimal_rate(self) -> float:
        return self.optimal / self.n

    def json(self) -> dict[str, Any]:
        return {
            "success_rate": self.success_rate, "success_interval": list(self.interval), "optimal_rate": self.optimal_rate,
            "mean_extra_actions": self.mean_extra, "mean_action_ratio": self.mean_ratio, "action_ratio": self.total_ratio,
        }

    def success_words(self) -> str:
        """``962/1,000 succeed (96.2 %, 95 % interval 94.8-97.3 %)``."""
        lo, hi = self.interval
        return (
            f"{self.successes:,}/{self.n:,} succeed ({_pct(self.success_rate)}, 95% interval {_pct(lo, False)}-{_pct(hi)})"
        )

    def line(self) -> str:
        """Successes, optimal episodes and, over the successes, the actions against the optimum's."""
        text = f"{self.success_words()}, {self.optimal:,}/{self.n:,} optimal ({_pct(self.optimal_rate)})"
        if self.mean_ratio is not None:
            text += (
                f", {self.mean_ratio:.3f}x the optimum's actions on average (all successes together "
                f"{self.total_ratio:.3f}x, {self.mean_extra:.2f} extra actions)"
            )
        return text


def _where(xy: Any, digits: int) -> str:
    return f"({xy[0]:.{digits}f}, {xy[1]:.{digits}f})"


def layout_name(r: Any, digits: int = 2) -> str:
    o = r.optimum
    return f"layout {o.index}: object {_where(o.object, digits)}, bin {_where(o.bin, digits)}"


def layout_rows(results: list) -> list[dict[str, Any]]:
    return [
        {
            "index": r.optimum.index, "object": list(r.optimum.object), "bin": list(r.optimum.bin),
            "success": r.result.success, "actions": r.result.actions, "return": r.result.reward,
            "least_actions": r.optimum.least_actions, "best_return": r.optimum.best_return, "optimal": r.optimal,
        }
        for r in results
    ]


def worst_of(results: list) -> list:
    """The layouts not played optimally: failures first, then the most extra actions."""
    return sorted(
        (r for r in results if not r.optimal),
        key=lambda r: (r.result.success, -(r.extra_actions or 0), r.optimum.index),
    )


def say_worst(worst: list, digits: int = 2) -> None:
    from uarm_tui.commands.common import plural
    from uarm_tui.width import say

    for r in worst[:WORST_SHOWN]:
        what = (
            f"{plural(r.extra_actions or 0, 'extra action')} "
            f"({r.result.actions} vs {r.optimum.least_actions})" if r.result.success
            else f"{r.result.outcome} after {r.result.actions} actions"
        )
        say(f"  worst: {layout_name(r, digits)}: {what}")


def _pct(x: float, sign: bool = True) -> str:
    text = f"{100 * x:.1f}".removesuffix(".0")
    return text + "%" if sign else text
