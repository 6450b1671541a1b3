"""What ``train`` prints: the live progress bar (stderr) and the closing summary."""

from __future__ import annotations

import collections
import sys
from pathlib import Path
from typing import Any

from uarm_tui.commands.common import episode_line
from uarm_tui.numbers import duration, per_second, percent, plural, signed

ROLLING = 100  # episodes in the progress bar's rolling success rate

STOP_TEXT = {
    "stopping_rule": "stopping rule (success in the least actions, no exploration, after the minimum episodes)",
    "max_episodes": "maximum episodes reached",
    "episode_budget": "--episodes budget used",
    "interrupted": "interrupted (Ctrl-C); saved what was learnt",
}
STOP_WORDS = {  # the same, short, for the one line of --quiet
    "stopping_rule": "stopped by the stopping rule",
    "max_episodes": "stopped at the episode cap",
    "episode_budget": "--episodes budget used",
    "interrupted": "interrupted",
}
LAYOUTS_RULE = "stopping rule (the greedy policy optimal on every training layout, after the minimum episodes)"


def warn(message: str) -> None:
    from uarm_tui.width import say

    say(message, sys.stderr, flush=True)


class ProgressBar:
    """The live status line on stderr: episodes done of those left to the cap (the
    stopping rule usually ends a run sooner) with a bar and the time left, then, as
    the width allows, the rolling success rate, the last episode, epsilon, steps per
    second and the time taken (``uarm_tui.progress`` drops those first), erased when
    the run ends. A no-op when disabled; an observer of the run otherwise."""

    def __init__(self, enabled: bool, run: Any, budget: int | None, console: Any = None) -> None:
        from uarm_tui.progress import StatusLine

        self.enabled = enabled
        self.run = run
        remaining = run.learn.max_episodes - run.progress.episodes
        self.total = min(remaining, budget) if budget is not None else remaining
        self.done = 0
        self.recent: collections.deque[bool] = collections.deque(maxlen=ROLLING)
        self.rate: float | None = None  # success rate of the recent episodes (set here, read by the redraw thread)
        self.last: Any = None
        self.steps0 = run.progress.steps
        # transient: gone once the run ends, as the solver's line; the summary below says
        # how it ended (a bar left at 2,502/10,000 with "ETA 2.0 s" read as still running)
        self.line = StatusLine(enabled, self.status, transient=True, console=console)

    def status(self) -> Any:
        """What the line shows now (``uarm_tui.progress.Status``)."""
        from uarm_tui.progress import Field, Status, eta, progress_count

        elapsed = self.line.elapsed
        fields = [Field("episode " + progress_count(self.done, self.total, "").strip(), 100)]
        if self.rate is not None:
            fields.append(Field(f"success {percent(self.rate)}", 40))
        if self.last is not None:
            fields.append(Field(f"last {signed(self.last.reward)} in {self.last.actions:,}", 20))
            fields.append(Field(f"eps {self.last.epsilon:.3f}", 10))
        actors = getattr(self.run, "actor_stats", None)
        if actors is not None:  # which actor played the last episode, and how the work is shared
            last = "" if self.last is None or self.last.actor is None else f" (last: {self.last.actor})"
            fields.append(Field(f"{actors.actors} actors{last}", 50))
        steps = self.run.progress.steps - self.steps0
        fields.append(Field(per_second(steps / elapsed if elapsed > 0 else 0.0, "step"), 30))
        fields.append(Field(f"{duration(elapsed)} taken", 15))
        fields.append(Field(eta(self.done, self.total, elapsed), 90))
        return Status(self.done, self.total, fields, bar_priority=80)

    def __enter__(self) -> "ProgressBar":
        self.line.__enter__()
        return self

    def on_episode(self, run: Any, r: Any) -> None:
        if not self.enabled:
            return
        self.done += 1
        self.recent.append(r.success)
        self.rate = sum(self.recent) / len(self.recent)
        self.last = r

    def __exit__(self, *exc: Any) -> None:
        self.line.__exit__(*exc)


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
        "visited_what": summary.visited_what,
        "first_success": summary.first_success,
        "first_optimal": summary.first_optimal,
        "optimum": {"least_actions": summary.least_actions, "best_return": summary.best_return},
        "layouts": summary.layouts,
        "optimal_layouts": summary.optimal_layouts,
        "test": episode_json(summary.test),
        **({"actors": summary.actor_report} if summary.actor_report is not None else {}),
    }


RESUMABLE = ("episode_budget", "interrupted")  # stops after which more training may follow


def _episode_or_never(k: int | None, reason: str) -> str:
    """When something first happened: ``episode 1,366``; ``never`` once a run has
    ended for good, ``not yet`` when it stopped part-way (a budget, Ctrl-C)."""
    if k is not None:
        return f"episode {k:,}"
    return "not yet" if reason in RESUMABLE else "never"


def actors_line(a: dict[str, Any]) -> str:
    """The actors' part of the run: who played what, and how busy the learner was."""
    applied = " + ".join(f"{n:,}" for n in a["applied"])
    if a.get("mode") == "hogwild":
        restarts = f"; {plural(a['restarts'], 'actor-learner')} started again" if a["restarts"] else ""
        cpu = "" if a["cpu_ms_per_episode"] is None else f", {a['cpu_ms_per_episode']:.3f} ms of CPU per episode"
        where = a["where"].replace("actor-learners", "actor-learner", 1) if a["actors"] == 1 else a["where"]
        return (
            f"{a['actors']} {where}, {applied} episodes{cpu}; {a['physics']:,} transitions simulated, "
            + ("each actor-learner simulating its own" if a["duplicated_physics"] is None
               else f"{a['duplicated_physics']:,} of them twice") + restarts
        )
    share = "" if a["learner_share"] is None else f"; the learner was busy {percent(a['learner_share'])} of the time"
    restarts = f"; {plural(a['restarts'], 'actor')} started again" if a["restarts"] else ""
    return (
        f"{a['actors']} {a['where']}, {applied} episodes applied{share}; "
        f"{a['physics']:,} transitions simulated, {a['duplicated_physics']:,} of them twice{restarts}"
    )


def print_summary(result: dict, test: Any, replays_dir: Path | None, *, quiet: bool) -> None:
    """The human summary (or, ``quiet``, one line)."""
    if quiet:
        from uarm_tui.width import say

        say(
            f"{result['table']}: {plural(result['total_episodes'], 'episode')} "
            f"({STOP_WORDS.get(result['stop_reason'], str(result['stop_reason']))}), "
            f"{plural(result['total_successes'], 'success')}, {result['wall_time']:.2f} s; {episode_line(test)}"
        )
        return
    from rich.console import Console
    from rich.table import Table

    from uarm_tui.width import two_column_rows

    console = Console(highlight=False)
    t = Table(title="training summary", show_header=False, title_justify="left")
    t.add_column(style="bold")
    t.add_column()
    rows: list[tuple[str, str]] = []

    def add(label: str, value: str) -> None:
        rows.append((label, value))

    first, last = result["first_episode"], result["total_episodes"]
    add("episodes", f"{result['episodes']:,} this run (episodes {first:,} to {last:,}), {last:,} in total")
    add("successes", f"{result['successes']:,} this run, {result['total_successes']:,} in total")
    several = result["layouts"] > 1
    reason = result["stop_reason"]
    add("stopped by", LAYOUTS_RULE if several and reason == "stopping_rule" else STOP_TEXT.get(reason, str(reason)))
    add("first success", _episode_or_never(result["first_success"], reason))
    add("first optimal policy", _episode_or_never(result["first_optimal"], reason))
    opt = result["optimum"]
    if several:
        add(
            "optimum",
            f"layout 0: {opt['least_actions']} actions, best return {signed(opt['best_return'])}; the greedy policy is "
            f"optimal on {result['optimal_layouts']:,} of {result['layouts']:,} layouts",
        )
    else:
        add("optimum", f"{plural(opt['least_actions'], 'action')}, best return {signed(opt['best_return'])}")
    speed = result["steps"] / result["wall_time"] if result["wall_time"] else 0.0
    add("steps", f"{result['steps']:,} this run ({per_second(speed, 'step')} of wall time)")
    add("wall time", f"{result['wall_time']:.2f} s")
    if "actors" in result:
        add("actors", actors_line(result["actors"]))
    add("table", f"{result['table']} ({result['table_bytes'] / 1024:,.1f} KiB, {result['visited_states']:,} {result.get('visited_what', 'states')})")
    add("episode CSV", result["csv"])
    add("run log", result["log"])
    if replays_dir is not None:
        add("replays", f"{len(result['replays'])} in {replays_dir}")
    for label, value in two_column_rows(rows, console.width):  # a long path breaks after a /, never cut
        t.add_row(label, value)
    console.print(t)
    console.print(episode_line(test))


def report(args: Any, paths: Any, outcome: Any) -> int:
    """``train``'s summary (table, JSON or one line) of its ``outcome`` (a
    ``commands.train.TrainOutcome``) and the exit status (130 after Ctrl-C)."""
    from uarm_tui.commands.common import print_json

    recorder = outcome.recorder
    result = result_json(outcome.summary, paths, [] if recorder is None else recorder.saved)
    if args.json:
        print_json(result)
    else:
        print_summary(result, outcome.summary.test, args.replays_dir if recorder is not None else None, quiet=args.quiet)
    return 130 if outcome.interrupted else 0
