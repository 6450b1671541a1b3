"""What ``train`` prints: the live progress bar (stderr) and the closing summary."""

from __future__ import annotations

import collections
import sys
import time
from pathlib import Path
from typing import Any

from uarm_tui.commands.common import episode_line

ROLLING = 100  # episodes in the progress bar's rolling success rate

STOP_TEXT = {
    "stopping_rule": "stopping rule (success in the least actions, no exploration, after the minimum episodes)",
    "max_episodes": "maximum episodes reached",
    "episode_budget": "--episodes budget used",
    "interrupted": "interrupted (Ctrl-C); saved what was learnt",
}
LAYOUTS_RULE = "stopping rule (the greedy policy optimal on every training layout, after the minimum episodes)"


def warn(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


class ProgressBar:
    """The rich progress bar on stderr: episode of the cap, rolling success rate,
    last reward and actions, epsilon, steps per second, elapsed and remaining time
    (to the cap: the stopping rule usually ends a run sooner). A no-op when disabled;
    an observer of the run otherwise."""

    def __init__(self, enabled: bool, run: Any, budget: int | None) -> None:
        self.enabled = enabled
        self.run = run
        remaining = run.learn.max_episodes - run.progress.episodes
        self.total = min(remaining, budget) if budget is not None else remaining
        self.bar: Any = None

    def __enter__(self) -> "ProgressBar":
        if not self.enabled:
            return self
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.recent: collections.deque[bool] = collections.deque(maxlen=ROLLING)
        self.t0 = time.perf_counter()
        self.steps0 = self.run.progress.steps
        self.bar = Progress(
            TextColumn("episode {task.fields[episode]:>7,}"),
            BarColumn(bar_width=24),
            MofNCompleteColumn(),
            TextColumn("success {task.fields[rate]:>5.1%}"),
            TextColumn("last {task.fields[reward]:>+4g} in {task.fields[actions]:>3}"),
            TextColumn("eps {task.fields[eps]:.3f}"),
            TextColumn("{task.fields[speed]:>7,.0f} steps/s"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self.bar.__enter__()
        self.task = self.bar.add_task(
            "train", total=self.total, episode=self.run.progress.episodes, rate=0.0,
            reward=0.0, actions=0, eps=self.run.next_epsilon(), speed=0.0,
        )
        return self

    def on_episode(self, run: Any, r: Any) -> None:
        if self.bar is None:
            return
        self.recent.append(r.success)
        elapsed = max(time.perf_counter() - self.t0, 1e-9)
        self.bar.update(
            self.task, advance=1, episode=r.episode, rate=sum(self.recent) / len(self.recent),
            reward=r.reward, actions=r.actions, eps=r.epsilon, speed=(run.progress.steps - self.steps0) / elapsed,
        )

    def __exit__(self, *exc: Any) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)


def result_json(summary: Any, paths: Any, replays: list[Path]) -> dict[str, Any]:
    """``train --json``: the run's summary (a ``learn.run.RunSummary``) and its files."""
    from uarm_tui.commands.common import episode_json

    return {
        "command": "train",
        "episodes": summary.run_episodes,
        "successes": summary.run_successes,
        "steps": summary.run_steps,
        "total_episodes": summary.episodes,
        "total_successes": summary.successes,
        "first_episode": summary.first_episode,
        "stopped_by_rule": summary.stopped_by_rule,
        "stop_reason": summary.stop_reason,
        "wall_time": summary.wall_time,
        "seed": summary.seed,
        "agent": summary.agent,
        "table": str(paths.table),
        "table_bytes": paths.table.stat().st_size,
        "csv": str(paths.csv),
        "log": str(paths.log),
        "replays": [str(p) for p in replays],
        "visited_states": summary.visited_states,
        "first_success": summary.first_success,
        "first_optimal": summary.first_optimal,
        "optimum": {"least_actions": summary.least_actions, "best_return": summary.best_return},
        "layouts": summary.layouts,
        "optimal_layouts": summary.optimal_layouts,
        "test": episode_json(summary.test),
    }


def _episode_or_none(k: int | None) -> str:
    return "none yet" if k is None else f"episode {k:,}"


def print_summary(result: dict, test: Any, replays_dir: Path | None, *, quiet: bool) -> None:
    """The human summary (or, ``quiet``, one line)."""
    if quiet:
        print(
            f"{result['table']}: {result['total_episodes']:,} episodes ({result['stop_reason']}), "
            f"{result['total_successes']:,} successes, {result['wall_time']:.2f} s; {episode_line(test)}"
        )
        return
    from rich.console import Console
    from rich.table import Table

    console = Console(highlight=False)
    t = Table(title="training summary", show_header=False, title_justify="left")
    t.add_column(style="bold")
    t.add_column()
    first, last = result["first_episode"], result["total_episodes"]
    t.add_row("episodes", f"{result['episodes']:,} this run (episodes {first:,} to {last:,}), {last:,} in total")
    t.add_row("successes", f"{result['successes']:,} this run, {result['total_successes']:,} in total")
    several = result["layouts"] > 1
    reason = result["stop_reason"]
    t.add_row("stopped by", LAYOUTS_RULE if several and reason == "stopping_rule" else STOP_TEXT.get(reason, str(reason)))
    t.add_row("first success", _episode_or_none(result["first_success"]))
    t.add_row("first optimal policy", _episode_or_none(result["first_optimal"]))
    opt = result["optimum"]
    if several:
        t.add_row(
            "optimum",
            f"layout 0: {opt['least_actions']} actions, best return {opt['best_return']:+g}; the greedy policy is "
            f"optimal on {result['optimal_layouts']:,} of {result['layouts']:,} layouts",
        )
    else:
        t.add_row("optimum", f"{opt['least_actions']} actions, best return {opt['best_return']:+g}")
    speed = result["steps"] / result["wall_time"] if result["wall_time"] else 0.0
    t.add_row("steps", f"{result['steps']:,} this run ({speed:,.0f} per second of wall time)")
    t.add_row("wall time", f"{result['wall_time']:.2f} s")
    t.add_row("table", f"{result['table']} ({result['table_bytes'] / 1024:,.1f} KiB, {result['visited_states']:,} states)")
    t.add_row("episode CSV", result["csv"])
    t.add_row("run log", result["log"])
    if replays_dir is not None:
        t.add_row("replays", f"{len(result['replays'])} in {replays_dir}")
    console.print(t)
    console.print(episode_line(test))
