"""The report of a results file: per group of runs, the median of each figure
and its 95 % bootstrap confidence interval.

The interval is the percentile bootstrap of the median: resample the group's
values with replacement ``resamples`` times, take each resample's median, and
report the 2.5th and 97.5th percentiles of those medians. The generator is
seeded from ``seed`` and the group's and figure's names, and the values are
sorted before they are resampled, so a report is the same every time and does
not depend on the order of the rows (the order runs finished) or of the groups.
Groups are listed sorted by their settings.

A run that never reached a figure (``first_optimal`` of a run that never found
the optimum) counts as *never*, above every finite value, in that figure's
median and interval: a median that dropped the failures would flatter the
learner that fails. A median or bound that is never is reported as ``never``.
Each estimate says how many runs it counts (``n``) and how many of them reached
the figure (``reached``). Failed runs count only in ``failed``.

The quantiles of the resampled medians are order statistics (``inverted_cdf``,
no interpolation), so a bound between a finite median and a never one is one of
the two, never a meaningless mixture.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from typing import Any, Mapping, Sequence

from uarm_tui.errors import UarmError
from uarm_tui.numbers import SIGNIFICANT
from uarm_tui.sweep.results import OK, SETTINGS_COLUMNS, learn_columns

RESAMPLES = 2_000
LEVEL = 0.95
# figure -> what it means (rule_episodes is derived: episodes of the runs the stopping rule stopped)
FIGURES = {
    "first_success": "episodes to the first success",
    "first_optimal": "episodes to the first optimal greedy policy",
    "rule_episodes": "episodes to the stopping rule",
    "episodes": "episodes run",
    "steps": "actions taken in training",
    "greedy_return": "greedy test return",
    "greedy_actions": "greedy test actions",
    "visited_states": "visited states",
    "wall_time": "wall time per run, s",
}
TABLE_FIGURES = ("first_success", "first_optimal", "rule_episodes", "wall_time")
NEVER_FIGURES = ("first_success", "first_optimal", "rule_episodes")  # a run may never reach these
NEVER = "never"  # in the table and in JSON, for a median or bound that is never
LABELS = {  # the table's short names (the caption and docs/sweeps.md say what they are)
    "first_success": "first success", "first_optimal": "first optimal", "rule_episodes": "stop rule",
    "episodes": "episodes", "steps": "steps", "greedy_return": "greedy return",
    "greedy_actions": "greedy actions", "visited_states": "states", "wall_time": "wall s",
}


@dataclasses.dataclass(frozen=True)
class Estimate:
    n: int  # runs counted
    median: float  # math.inf: never
    ci_low: float
    ci_high: float
    reached: int  # runs of the n that reached the figure (a finite value)

    def to_dict(self) -> dict[str, Any]:
        return {"n": self.n, "reached": self.reached,
                **{k: NEVER if math.isinf(v) else v for k, v in
                   (("median", self.median), ("ci_low", self.ci_low), ("ci_high", self.ci_high))}}


def bootstrap_median(values: Sequence[float], rng: Any, resamples: int = RESAMPLES, level: float = LEVEL) -> Estimate | None:
    """The median of ``values`` (``inf`` for never) and its percentile-bootstrap interval
    (``None`` for no values). The values are sorted first: their order cannot matter."""
    import numpy as np

    x = np.sort(np.asarray(values, dtype=float))
    n = len(x)
    if n == 0:
        return None
    reached = int(np.isfinite(x).sum())
    median = float(np.median(x))
    if n == 1:
        return Estimate(1, median, median, median, reached)
    medians = np.empty(resamples)
    batch = max(1, 1_000_000 // n)  # bounded memory for big groups
    for start in range(0, resamples, batch):
        stop = min(resamples, start + batch)
        medians[start:stop] = np.median(x[rng.integers(0, n, size=(stop - start, n))], axis=1)
    tail = (1.0 - level) / 2
    lo, hi = np.quantile(medians, [tail, 1 - tail], method="inverted_cdf")
    return Estimate(n, median, float(lo), float(hi), reached)


def setting_columns() -> tuple[str, ...]:
    return (*SETTINGS_COLUMNS, *learn_columns())


def default_by(rows: Sequence[Mapping[str, Any]]) -> tuple[str, ...]:
    """Group by every setting that varies in the file except the seed, else by agent."""
    skip = ("seed", "scene_digest")  # the seeds are the replicates; a scene's name names its digest
    varying = tuple(c for c in setting_columns() if c not in skip and len({_hashable(r.get(c)) for r in rows}) > 1)
    return varying or ("agent",)


def _hashable(v: Any) -> Any:
    return repr(v)


def check_by(by: Sequence[str], rows: Sequence[Mapping[str, Any]], where: str | None = None) -> tuple[str, ...]:
    known = rows[0].keys() if rows else setting_columns()
    for name in by:
        if name not in known:
            raise UarmError(f"unknown column {name!r} (settings: {', '.join(setting_columns())})", where)
    return tuple(by)


def figure_value(row: Mapping[str, Any], figure: str) -> float | None:
    """A run's value of a figure: ``inf`` for one it never reached, ``None`` for none."""
    if figure == "rule_episodes":
        return float(row["episodes"]) if row.get("stopped_by_rule") is True and row.get("episodes") is not None else math.inf
    value = row.get(figure)
    if value is None or isinstance(value, (bool, str)):
        return math.inf if figure in NEVER_FIGURES else None
    return float(value)


def _order(value: Any) -> tuple[Any, ...]:
    """A sort key for settings of any type: numbers by value, then text, then none."""
    if value is None:
        return (3, 0.0, "")
    if isinstance(value, bool):
        return (1, float(value), "")
    if isinstance(value, (int, float)):
        return (0, float(value), "")
    return (2, 0.0, str(value))


def group_report(
    rows: Sequence[Mapping[str, Any]], by: Sequence[str], *, seed: int = 0, resamples: int = RESAMPLES,
    figures: Sequence[str] = tuple(FIGURES),
) -> list[dict[str, Any]]:
    """One entry per group (sorted by its settings): its settings, counts and estimates."""
    import numpy as np

    groups: dict[tuple[str, ...], list[Mapping[str, Any]]] = {}
    labels: dict[tuple[str, ...], dict[str, Any]] = {}
    for row in rows:
        label = tuple(_hashable(row.get(c)) for c in by)
        groups.setdefault(label, []).append(row)
        labels.setdefault(label, {c: row.get(c) for c in by})
    report = []
    for label in sorted(groups, key=lambda lab: tuple(_order(labels[lab][c]) for c in by)):
        members = groups[label]
        ok = [r for r in members if r.get("status") == OK]
        entry: dict[str, Any] = {
            "group": labels[label],
            "runs": len(members),
            "failed": len(members) - len(ok),
            "reached_optimum": sum(r.get("first_optimal") is not None for r in ok),
            "stopped_by_rule": sum(r.get("stopped_by_rule") is True for r in ok),
            "figures": {},
        }
        for figure in figures:
            values = [v for v in (figure_value(r, figure) for r in ok) if v is not None]
            rng = np.random.default_rng([seed, zlib.crc32(repr((label, figure)).encode())])
            est = bootstrap_median(values, rng, resamples)
            entry["figures"][figure] = None if est is None else est.to_dict()
        report.append(entry)
    return report


def show_number(value: float | str, figure: str) -> str:
    if value == NEVER or (isinstance(value, float) and math.isinf(value)):
        return NEVER
    if figure == "wall_time":
        return f"{value:,.2f}"
    if figure == "greedy_return":
        return f"{value:+,.1f}" if not float(value).is_integer() else f"{value:+,.0f}"
    return f"{value:,.0f}" if float(value).is_integer() else f"{value:,.1f}"


def show_estimate(est: Mapping[str, Any] | None, figure: str) -> str:
    if est is None:
        return "-"
    return f"{show_number(est['median'], figure)} [{show_number(est['ci_low'], figure)}, {show_number(est['ci_high'], figure)}]"


def show_setting(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def print_report(report: Sequence[Mapping[str, Any]], by: Sequence[str], figures: Sequence[str] = TABLE_FIGURES,
                 title: str = "sweep report", console: Any = None) -> None:
    """The human table: per group its counts, then one line per figure: n, median, 95 % interval.
    Where that table is wider than the console (a terminal of 80 columns), each group is stacked
    instead: a line of its settings and counts, then a narrow table of its figures, so that no
    cell is cut (``uarm_tui.width``)."""
    from rich.console import Console

    from uarm_tui.width import table_width

    if console is None:
        console = Console(highlight=False, width=table_width())
    heading = f"{title}: median and 95 % bootstrap CI per group"
    caption = ("optimal: runs whose greedy policy became optimal; rule: runs the stopping rule stopped; reached: runs "
               "that reached the figure, of the runs counted (a run that never reached it counts as never, above every "
               "number, in the median and CI); " + "; ".join(f"{LABELS[f]}: {FIGURES[f]}" for f in figures))
    wide = _wide_table(report, by, figures, heading, caption)
    if console.measure(wide, options=console.options.update_width(10**6)).maximum <= console.width:  # unclamped
        console.print(wide)
    else:
        _print_stacked(console, report, by, figures, heading, caption)


def _counts(entry: Mapping[str, Any]) -> tuple[str, str, str]:
    """A group's runs (and failures), runs that reached the optimum, runs the rule stopped."""
    ok = entry["runs"] - entry["failed"]
    return (f"{entry['runs']:,}" + (f", {entry['failed']:,} failed" if entry["failed"] else ""),
            f"{entry['reached_optimum']:,}/{ok:,}", f"{entry['stopped_by_rule']:,}/{ok:,}")


def _figure_cells(entry: Mapping[str, Any], figure: str) -> tuple[str, str]:
    est = entry["figures"].get(figure)
    return ("0", "-") if est is None else (f"{est['reached']:,}/{est['n']:,}", show_estimate(est, figure))


def _wide_table(report: Sequence[Mapping[str, Any]], by: Sequence[str], figures: Sequence[str], heading: str,
                caption: str) -> Any:
    from rich.table import Table

    t = Table(title=heading, title_justify="left", caption=caption, caption_justify="left")
    for c in by:
        t.add_column(c, no_wrap=True)
    for name in ("runs", "optimal", "rule", "figure", "reached", "median [95 % CI]"):
        t.add_column(name, justify="left" if name == "figure" else "right", no_wrap=True)
    for entry in report:
        head = [*(show_setting(entry["group"][c]) for c in by), *_counts(entry)]
        for i, figure in enumerate(figures):
            t.add_row(*(head if i == 0 else [""] * len(head)), LABELS[figure], *_figure_cells(entry, figure),
                      end_section=i == len(figures) - 1)
    return t


def _print_stacked(console: Any, report: Sequence[Mapping[str, Any]], by: Sequence[str], figures: Sequence[str],
                   heading: str, caption: str) -> None:
    """Per group: ``agent qlearning: 30 runs, optimal 30/30, rule 30/30``, then its figures, one row each."""
    from rich.table import Table
    from rich.text import Text

    console.print(Text(heading))
    for entry in report:
        runs, optimal, rule = _counts(entry)
        settings = ", ".join(f"{c} {show_setting(entry['group'][c])}" for c in by)
        console.print(Text(f"{settings}: runs {runs}, optimal {optimal}, rule {rule}"))
        t = Table()
        t.add_column("figure", no_wrap=True)
        for name in ("reached", "median", "95 % CI"):
            t.add_column(name, justify="right", no_wrap=True)
        for figure in figures:
            reached, shown = _figure_cells(entry, figure)
            median, _, interval = shown.partition(" ")
            t.add_row(LABELS[figure], reached, median, interval)
        console.print(t)
    console.print(Text(caption))


def for_people(value: Any, digits: int = SIGNIFICANT) -> Any:
    """A JSON value with every float rounded to ``digits`` significant digits (``1.54105``,
    not ``1.5410499999999998``), in dicts and lists at any depth; the rest unchanged."""
    if isinstance(value, float):
        return float(f"{value:.{digits}g}") if math.isfinite(value) else value
    if isinstance(value, Mapping):
        return {k: for_people(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [for_people(v, digits) for v in value]
    return value
