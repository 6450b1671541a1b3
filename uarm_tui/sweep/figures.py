"""``compare``'s figure: the learners' curves on one episode axis and the headline figure.

What each panel shows, and why a stopped run carries its last value: docs/sweeps.md, "compare.png"."""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

from uarm_tui.atomic import write_bytes_atomic
from uarm_tui.errors import install_hint

PLOT_INSTALL = install_hint("plot")
LEGEND = {  # the report's legend
    "success, no exploration": "#2ca02c",
    "success with exploration": "#87ceeb",
    "failure": "#d62728",
    "the run had stopped": "#d9d9d9",
}
WINDOW = 50  # episodes in the rolling mean of the comparison curves
DETAIL_WINDOW = 10  # and of each agent's reward and actions (nearly the raw series)
RASTER_DPI = 110
CARRIED = "stopped runs carry their last value"


def have_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def rolling_mean(values: Any, window: int) -> Any:
    """Mean of the last ``window`` values at each episode (fewer at the start)."""
    import numpy as np

    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        return x
    c = np.cumsum(x)
    out = c.copy()
    out[window:] = c[window:] - c[:-window]
    counts = np.minimum(np.arange(1, len(x) + 1), window)
    return out / counts


def stack(series: Sequence[Sequence[float]], length: int | None = None, carry: bool = True) -> Any:
    """Runs of different lengths as one array of ``length`` columns (default the longest run),
    each run's last value carried forward after it stopped (``carry``), else NaN."""
    import numpy as np

    longest = max((len(s) for s in series), default=0) if length is None else length
    grid = np.full((len(series), longest), np.nan)
    for i, s in enumerate(series):
        n = min(len(s), longest)
        grid[i, :n] = s[:n]
        if carry and n:
            grid[i, n:] = s[n - 1]
    return grid


def mean_band(grid: Any) -> tuple[Any, Any, Any]:
    """Per episode: the mean over the runs that have a value, and mean ± 1.96 standard errors."""
    import numpy as np

    counts = np.sum(~np.isnan(grid), axis=0)
    n = np.maximum(counts, 1)
    mean = np.nansum(grid, axis=0) / n
    squares = np.nansum((grid - mean) ** 2, axis=0)
    variance = np.where(counts > 1, squares / np.maximum(counts - 1, 1), 0.0)  # one run: no band
    half = 1.96 * np.sqrt(variance / n)
    return mean, mean - half, mean + half


def smoothed_band(series: Sequence[Sequence[float]], window: int, length: int,
                  bounds: tuple[float, float] | None = None) -> tuple[Any, Any, Any]:
    """Each run's rolling mean, carried forward to ``length`` episodes; the mean over the runs
    and its band, clipped to ``bounds`` (a rate's [0, 1])."""
    import numpy as np

    mean, lo, hi = mean_band(stack([rolling_mean(s, window) for s in series], length))
    if bounds is not None:
        mean, lo, hi = (np.clip(a, *bounds) for a in (mean, lo, hi))
    return mean, lo, hi


def success_codes(curves: Mapping[str, Any]) -> list[float]:
    """Per episode: 2 success with no exploration, 1 success with exploration, 0 failure."""
    return [(2.0 if e == 0 else 1.0) if s else 0.0 for s, e in zip(curves["success"], curves["explorations"])]


def _band(ax: Any, series: Sequence[Sequence[float]], length: int, color: str, label: str | None, window: int,
          bounds: tuple[float, float] | None = None) -> None:
    import numpy as np

    if not series or length == 0:
        return
    mean, lo, hi = smoothed_band(series, window, length, bounds)
    episodes = np.arange(1, length + 1)
    ax.plot(episodes, mean, color=color, lw=1.2, label=label, rasterized=True)
    ax.fill_between(episodes, lo, hi, color=color, alpha=0.2, lw=0, rasterized=True)


def _success_strips(ax: Any, runs: Sequence[Mapping[str, Any]], labels: Sequence[int], length: int) -> None:
    """One strip per seed: red where an episode failed, a tick per success in its colour
    (ticks, not pixels, so that a lone success among thousands of episodes still shows),
    grey after the run stopped. Rasterised: thousands of ticks would make a huge SVG."""
    from matplotlib.collections import PolyCollection

    def box(i: int, start: float, end: float) -> list[tuple[float, float]]:
        return [(start, i - 0.4), (end, i - 0.4), (end, i + 0.4), (start, i + 0.4)]

    ran = [len(r["success"]) for r in runs]
    ax.add_collection(PolyCollection([box(i, 0.5, n + 0.5) for i, n in enumerate(ran)],
                                     facecolors=LEGEND["failure"], edgecolors="none", rasterized=True))
    stopped = [box(i, n + 0.5, length + 0.5) for i, n in enumerate(ran) if n < length]
    if stopped:
        ax.add_collection(PolyCollection(stopped, facecolors=LEGEND["the run had stopped"], edgecolors="none", rasterized=True))
    for code, colour in ((1.0, LEGEND["success with exploration"]), (2.0, LEGEND["success, no exploration"])):
        positions = [[k + 1 for k, c in enumerate(success_codes(r)) if c == code] for r in runs]
        if any(positions):
            ax.eventplot(positions, lineoffsets=range(len(runs)), linelengths=0.8, linewidths=0.8, colors=colour,
                         rasterized=True)
    ax.set_ylim(len(runs) - 0.5, -0.5)
    step = max(1, len(labels) // 10)
    ax.set_yticks(range(0, len(labels), step), [str(s) for s in labels[::step]])


def _headline(ax: Any, agents: Sequence[str], table: Mapping[str, Mapping[str, Any]], colours: Sequence[str],
              length: int) -> None:
    """Median episodes to the first optimal greedy policy and its 95 % CI, per learner."""
    right = max(length, 1) * 1.08  # where "never" is drawn: past the episode axis's end
    for y, (agent, colour) in enumerate(zip(agents, colours)):
        entry = table.get(agent) or {}
        est = (entry.get("figures") or {}).get("first_optimal")
        if est is None:
            ax.text(0, y, "  no runs", va="center", fontsize="small")
            continue

        def at(v: Any) -> float:
            return right if v == "never" or (isinstance(v, float) and math.isinf(v)) else float(v)

        median, lo, hi = at(est["median"]), at(est["ci_low"]), at(est["ci_high"])
        ax.plot([lo, hi], [y, y], color=colour, lw=3, solid_capstyle="butt")
        ax.plot([median], [y], marker="D" if est["median"] != "never" else ">", color="black", ms=6)
        shown = "never" if est["median"] == "never" else f"{float(est['median']):,.0f}"
        ax.text(median, y - 0.28, f"{shown}  ({est['reached']}/{est['n']} reached)", ha="center", va="bottom", fontsize="small")
    ax.axvline(right, color="grey", lw=0.8, ls=":")
    ax.text(right, -0.6, "never", ha="center", va="center", fontsize="small", color="grey")
    ax.set_xlim(0, right * 1.1)
    ax.set_ylim(len(agents) - 0.5, -0.7)
    ax.set_yticks(range(len(agents)), list(agents))
    ax.set(title="episodes to the first optimal policy\n(median ◆, 95 % bootstrap CI; never counts as never)", xlabel="episode")
    ax.grid(alpha=0.3, axis="x")


def draw_compare(
    agents: Sequence[str], curves: Mapping[str, Sequence[Mapping[str, Any]]], seeds: Mapping[str, Sequence[int]],
    table: Mapping[str, Mapping[str, Any]] | None = None, window: int = WINDOW,
) -> Any:
    """The figure (a matplotlib ``Figure``); ``curves[agent]`` holds one mapping per seed,
    ``table[agent]`` the report's entry of the agent (for the headline panel)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    n = len(agents)
    length = max((len(r["success"]) for a in agents for r in curves.get(a, [])), default=0)
    fig = Figure(figsize=(15, 3.0 * (n + 1)), layout="constrained")
    grid = fig.add_gridspec(n + 1, 6)
    ax_return = fig.add_subplot(grid[0, 0:2])
    ax_rate = fig.add_subplot(grid[0, 2:4], sharex=ax_return)
    ax_head = fig.add_subplot(grid[0, 4:6])
    colours = [f"C{i}" for i in range(n)]
    for agent, colour in zip(agents, colours):
        runs = curves.get(agent, [])
        label = f"{agent} ({len(runs)} seeds)"
        _band(ax_return, [r["reward"] for r in runs], length, colour, label, window)
        _band(ax_rate, [[1.0 if s else 0.0 for s in r["success"]] for r in runs], length, colour, label, window, (0.0, 1.0))
    ax_return.set(title=f"return per episode: mean over all seeds, 95 % band\n(rolling {window}; {CARRIED})",
                  xlabel="episode", ylabel="return")
    ax_rate.set(title=f"success rate: mean over all seeds, 95 % band\n(rolling {window}; {CARRIED})",
                xlabel="episode", ylabel="success rate", ylim=(0.0, 1.0))
    _headline(ax_head, agents, table or {}, colours, length)
    fig.legend(handles=[Patch(color=c, label=k) for k, c in LEGEND.items()], loc="outside lower center", ncol=4,
               title="success per episode (the report's legend); bands: 95 % confidence")
    for ax in (ax_return, ax_rate):
        if any(curves.get(a) for a in agents):
            ax.legend(loc="best", fontsize="small")
        ax.grid(alpha=0.3)
    episode_axes = [ax_return, ax_rate]
    for row, (agent, colour) in enumerate(zip(agents, colours), start=1):
        runs = curves.get(agent, [])
        ax_s = fig.add_subplot(grid[row, 0:2], sharex=ax_return)
        ax_r = fig.add_subplot(grid[row, 2:4], sharex=ax_return)
        ax_a = fig.add_subplot(grid[row, 4:6], sharex=ax_return)
        _success_strips(ax_s, runs, list(seeds.get(agent, range(len(runs)))), length)
        ax_s.set(title=f"{agent}: success per episode", xlabel="episode", ylabel="seed")
        _band(ax_r, [r["reward"] for r in runs], length, colour, None, DETAIL_WINDOW)
        ax_r.set(title=f"{agent}: reward per episode", xlabel="episode", ylabel=f"reward (mean, rolling {DETAIL_WINDOW})")
        _band(ax_a, [r["actions"] for r in runs], length, colour, None, DETAIL_WINDOW)
        ax_a.set(title=f"{agent}: actions per episode", xlabel="episode", ylabel=f"actions (mean, rolling {DETAIL_WINDOW})")
        for ax in (ax_r, ax_a):
            ax.grid(alpha=0.3)
        episode_axes += [ax_s, ax_r, ax_a]
    for ax in episode_axes:  # one episode range for every panel
        ax.set_xlim(0.5, max(length, 1) + 0.5)
    return fig


def save_figure(fig: Any, stem: Path) -> list[Path]:
    """``STEM.png`` and ``STEM.svg``, each written atomically (the SVG's dense layers as images)."""
    saved = []
    for fmt, extra in (("png", {"dpi": 110}), ("svg", {"metadata": {"Date": None}, "dpi": RASTER_DPI})):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=fmt, **extra)
        saved.append(write_bytes_atomic(stem.with_suffix(f".{fmt}"), buffer.getvalue()))
    return saved
