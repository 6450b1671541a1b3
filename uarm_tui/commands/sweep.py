"""``uarm-tui sweep``: a grid of training runs on every core or a Ray cluster, and its report.

``uarm-tui sweep SWEEP.toml`` expands the file's axes to runs, skips those already
in ``DIR/results.csv`` and runs the rest (``--workers N`` local processes, or
``--ray [ADDRESS]``), appending one row per finished run. ``--dry-run`` prints
the plan and a time estimate. ``uarm-tui sweep --report results.csv`` prints the
median and 95 % bootstrap interval of each figure per group (docs/sweeps.md).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from uarm_tui.commands.common import add_actor_flags, number_type
from uarm_tui.errors import UarmError, install_hint
from uarm_tui.settings import Range
from uarm_tui.width import say

WORKERS_RANGE = Range(1, 4096)
RESAMPLES_RANGE = Range(100, 1_000_000)
SEED_TEXT_RANGE = Range(0, 2**32 - 1)
LOCAL_RAY = ""  # --ray with no address
RESULTS_NAME = "results.csv"
CALIBRATION_EPISODES = 300


def print_people_json(obj: dict[str, Any]) -> None:
    """``--json``'s object with every float rounded to six significant digits (docs/sweeps.md)."""
    from uarm_tui.commands.common import print_json
    from uarm_tui.sweep.report import for_people

    print_json(for_people(obj))


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def add_executor_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--workers", type=number_type("--workers", WORKERS_RANGE, True), metavar="N",
        help=f"local worker processes, in {WORKERS_RANGE} (default: every core, {default_workers()} here, divided by the "
        "most actors a run has, [learn] actors; 1 runs in this process)",
    )
    g.add_argument(
        "--ray", nargs="?", const=LOCAL_RAY, metavar="ADDRESS",
        help="run each training run as a Ray task: 'auto' for a running cluster (ray start --head), "
        f"ray://HOST:10001 for Ray client, nothing for a local Ray; needs {install_hint('ray')}",
    )


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a grid of training runs (agents x seeds x settings x scenes) in parallel, or report on one",
        description="Expand SWEEP.toml to its grid of runs and run those not yet in DIR/results.csv, on local "
        "processes or Ray; each finished run appends one row. With --report, print per group the median "
        "and 95 % bootstrap confidence interval of each figure.",
    )
    p.add_argument("sweep", nargs="?", type=Path, metavar="SWEEP.toml", help="the sweep file (docs/sweeps.md)")
    p.add_argument("--out", type=Path, metavar="DIR", help="where results.csv goes (default sweeps/<SWEEP file stem>/)")
    add_executor_flags(p)
    p.add_argument("--dry-run", action="store_true", help="print the plan (runs, axes) and a time estimate from a short calibration run; run nothing")
    p.add_argument("--keep-tables", type=Path, metavar="DIR", help="also save every run's table, episode CSV and log in DIR")
    p.add_argument("--repair", action="store_true", help="drop a torn last line of results.csv (a cut-off write) instead of refusing the file")
    p.add_argument("--retry-failed", action="store_true", help="drop the rows of failed runs from results.csv and run them again")
    add_actor_flags(p, ray=False)  # every run's actors are local processes of the process that trains it
    g = p.add_argument_group("report")
    g.add_argument("--report", type=Path, metavar="RESULTS.csv", help="print the report of a results file instead of running")
    g.add_argument("--by", metavar="COL,COL", help="group by these columns (default: every setting that varies, but the seed)")
    add_report_flags(g)
    o = p.add_mutually_exclusive_group()
    o.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of the table")
    o.add_argument("--quiet", action="store_true", help="no progress display, only a one-line result")
    p.set_defaults(run=run)


def add_report_flags(g: Any) -> None:
    g.add_argument(
        "--resamples", type=number_type("--resamples", RESAMPLES_RANGE, True), default=2_000, metavar="N",
        help=f"bootstrap resamples (default 2,000); in {RESAMPLES_RANGE}",
    )
    g.add_argument(
        "--bootstrap-seed", type=number_type("--bootstrap-seed", SEED_TEXT_RANGE, True), default=0, metavar="N",
        help=f"seed of the bootstrap's generator, in {SEED_TEXT_RANGE} (default 0)",
    )


def run(args: argparse.Namespace) -> int:
    if args.report is not None:
        if args.sweep is not None:
            raise UarmError("give either SWEEP.toml or --report RESULTS.csv, not both")
        return report(args)
    if args.sweep is None:
        raise UarmError("give a sweep file (uarm-tui sweep SWEEP.toml) or --report RESULTS.csv")
    return sweep(args)


def make_executor(args: argparse.Namespace, todo: int, actors: int = 1) -> Any:
    """``actors``: the most actor processes a run starts; by default each run then
    gets that many cores (``default_workers() // actors`` workers, at least one)."""
    from uarm_tui.hosting.ray_connection import import_ray
    from uarm_tui.sweep.executors import PoolExecutor, RayExecutor, SerialExecutor

    if args.ray is not None:
        import_ray(args.ray or None)  # before anything else: one line if it (or its client) is not installed
        return RayExecutor(args.ray or None)
    workers = args.workers or max(1, default_workers() // actors)
    if workers == 1 or todo <= 1:
        return SerialExecutor()
    return PoolExecutor(min(workers, todo))


def most_actors(runs: Any) -> int:
    """The most parallel actors any of ``runs`` starts (1: none has actors)."""
    return max((int(r.learn.get("actors", 1)) for r in runs), default=1)


def start_executor(args: argparse.Namespace, todo: int, actors: int = 1) -> Any:
    """The executor, connected if it is Ray (so a cluster that cannot be reached is refused
    before any file is written), and a line on stderr saying which Ray the runs go to."""
    import sys

    executor = make_executor(args, todo, actors)
    connect = getattr(executor, "connect", None)
    if connect is not None:
        connect()
        say(f"uarm-tui: Ray: {executor.cluster}", file=sys.stderr)
    return executor


def close_executor(executor: Any) -> None:
    close = getattr(executor, "close", None)
    if close is not None:
        close()


def sweep(args: argparse.Namespace) -> int:
    import sys

    from uarm_tui.atomic import ensure_dir
    from uarm_tui.sweep.engine import SweepCancelled, SweepLatch, run_sweep, stdout_to_stderr
    from uarm_tui.sweep.executors import PoolExecutor
    from uarm_tui.commands.common import actor_settings
    from uarm_tui.sweep.plan import load_plan, with_outputs
    from uarm_tui.sweep.results import ResultsFile, uses_actors

    plan = load_plan(args.sweep, learn=actor_settings(args))
    actors = most_actors(plan.runs)
    out = args.out if args.out is not None else Path("sweeps") / args.sweep.stem
    results_path = out / RESULTS_NAME
    if args.dry_run:
        return dry_run(args, plan, results_path)
    with stdout_to_stderr():
        executor = start_executor(args, len(plan.runs), actors)  # before any file: "--ray needs Ray" comes first
        try:
            keep = ensure_dir(args.keep_tables) if args.keep_tables is not None else None
            runs = with_outputs(plan.runs, keep)
            results = ResultsFile(ensure_dir(out) / RESULTS_NAME, repair=args.repair, drop_failed=args.retry_failed,
                                  actors=uses_actors(runs))
            if results.repaired is not None:
                say(f"uarm-tui: warning: {results.path}: dropped the torn line {results.repaired} (its run is redone)", file=sys.stderr)
            todo = sum(r.key not in results.keys for r in runs)
            if todo < executor.workers and isinstance(executor, PoolExecutor):
                executor = make_executor(args, todo, actors)  # no idle workers for a nearly finished sweep
            show = not (args.json or args.quiet) and sys.stderr.isatty()
            cancelled = False
            try:
                with SweepLatch(quiet=args.json) as stop:
                    outcome = run_sweep(runs, results, executor, stop, show_progress=show)
            except SweepCancelled as exc:  # Ctrl-C again: the summary still says what was recorded
                outcome, cancelled = exc.result, True
        finally:
            close_executor(executor)
    summary = {
        "command": "sweep", "sweep": str(args.sweep), "results": str(results.path), "runs": outcome.total,
        "already_done": outcome.skipped, "done": outcome.done, "failed": outcome.failed,
        "remaining": outcome.remaining, "interrupted": outcome.interrupted, "executor": executor.name,
        "workers": executor.workers, "cluster": getattr(executor, "cluster", None) or None,
        "wall_time": round(outcome.wall_time, 4),
    }
    if args.json:
        print_people_json(summary)
    else:
        say(summary_line(summary))
    if cancelled:
        say(f"uarm-tui: interrupted again: cancelled the running runs; every finished run is in {results.path} "
            "(the same command resumes)", file=sys.stderr)
    elif outcome.interrupted and not args.json:
        say(f"uarm-tui: interrupted: {outcome.remaining:,} runs not run; the same command resumes", file=sys.stderr)
    return 130 if outcome.interrupted else 0


def summary_line(s: dict[str, Any]) -> str:
    rate = s["done"] / s["wall_time"] if s["wall_time"] else 0.0
    where = "in this process" if s["executor"] == "serial" else f"on {s['executor']} ({s['workers']} workers)" if s["workers"] else f"on {s['executor']}"
    failed = f" ({s['failed']:,} failed)" if s["failed"] else ""
    return (
        f"{s['results']}: {s['done']:,} runs done{failed} {where} in {s['wall_time']:,.1f} s "
        f"({rate:,.2f} runs/s); {s['already_done']:,} were already there, {s['remaining']:,} remain, "
        f"{s['runs']:,} in the grid (report: uarm-tui sweep --report {s['results']})"
    )


def dry_run(args: argparse.Namespace, plan: Any, results_path: Path) -> int:
    from uarm_tui.sweep.results import read_checked, torn_message, uses_actors

    done_keys: set[str] = set()
    if results_path.exists():
        contents = read_checked(results_path, uses_actors(plan.runs))  # refused as the sweep would refuse it
        done_keys = {r["key"] for r in contents.rows}
        if contents.torn_line is not None:
            import sys

            say(f"uarm-tui: warning: {results_path}: {torn_message(contents.torn_line)}", file=sys.stderr)
    todo = [r for r in plan.runs if r.key not in done_keys]
    estimate, failures = calibrate_some(todo)
    if args.ray is not None:
        workers, where = None, "Ray" + (f" at {args.ray}" if args.ray else " (local)")
    else:
        workers = args.workers or max(1, default_workers() // most_actors(plan.runs))
        where = "this process" if workers == 1 else f"{workers} worker processes"
    plan_json = {
        "command": "sweep --dry-run", "sweep": str(args.sweep), "results": str(results_path), "runs": len(plan.runs),
        "already_done": len(plan.runs) - len(todo), "to_run": len(todo),
        "axes": {k: list(v) for k, v in plan.axes.items()}, "executor": where, "workers": workers,
        "estimate": estimate, "calibration_failures": failures,
    }
    if estimate:
        per_worker = len(todo) / (workers or 1)
        estimate["total_seconds_low"] = round(estimate["run_seconds_low"] * per_worker, 1)
        estimate["total_seconds_high"] = round(estimate["run_seconds_high"] * per_worker, 1)
    if args.json:
        print_people_json(plan_json)
        return 0
    say(f"sweep {args.sweep}: {len(plan.runs):,} runs, {len(todo):,} to run "
          f"({len(plan.runs) - len(todo):,} already in {results_path}), on {where}")
    for name, values in plan.axes.items():
        say(f"  {name:<14} {len(values):>5,} x  {show_axis(values)}")
    if estimate:
        rate = estimate["seconds_per_episode"]
        low, high = estimate["episodes_low"], estimate["episodes_high"]
        say(f"calibration: {estimate['calibration_episodes']:,} episodes of the first run in "
              f"{estimate['calibration_seconds']:.2f} s ({rate * 1000:.3f} ms per episode, early training: an upper rate)")
        per = "" if workers else " (one worker; divide by the cluster's CPUs)"
        if low == high:
            say(f"estimate: {low:,} episodes per run, {show_time(estimate['total_seconds_low'])} in all{per}")
        else:
            say(f"estimate: {show_time(estimate['total_seconds_low'])} if runs stop at min_episodes ({low:,}), "
                  f"up to {show_time(estimate['total_seconds_high'])} if every run goes to max_episodes ({high:,}){per}")
    for failure in failures:
        say(f"calibration failed: run {failure['run']} ({failure['scene']}, {failure['agent']}, seed {failure['seed']}): "
              f"{failure['error']}; runs like it will be recorded as errors (status error) and the sweep goes on")
    return 0


def calibrate_some(todo: Any, attempts: int = 3) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The estimate from the first run to do that can train, trying the first run of up to
    ``attempts`` settings (scene and learning settings); and the failures met on the way."""
    import json

    failures: list[dict[str, Any]] = []
    tried: set[str] = set()
    for run in todo:
        setting = json.dumps([run.scene_digest, dict(run.learn), run.budget], sort_keys=True)
        if setting in tried:
            continue
        tried.add(setting)
        try:
            return calibrate(run), failures
        except UarmError as exc:
            failures.append({"run": run.key, "scene": run.scene_name, "agent": run.agent, "seed": run.seed,
                             "error": exc.problem})
        if len(tried) >= attempts:
            break
    return {}, failures


def calibrate(run: Any) -> dict[str, Any]:
    """Time a short piece of one real run: seconds per episode early in training, times
    the episodes a run may take (its budget, or min_episodes to max_episodes)."""
    import dataclasses
    import time

    from uarm_tui.sweep.worker import execute

    min_e, max_e = int(run.learn["min_episodes"]), int(run.learn["max_episodes"])
    low, high = (run.budget, run.budget) if run.budget is not None else (max(min_e, 1), max_e)
    low, high = min(low, max_e), min(high, max_e)
    episodes = min(CALIBRATION_EPISODES, high)
    t0 = time.perf_counter()
    outcome = execute(dataclasses.replace(run, budget=episodes, save_to=None, keep_curves=False))
    seconds = time.perf_counter() - t0
    if outcome.failed:
        raise UarmError(str(outcome.row['error']))
    ran = int(outcome.row["episodes"] or episodes)
    rate = seconds / max(ran, 1)
    return {
        "calibration_episodes": ran, "calibration_seconds": round(seconds, 4), "seconds_per_episode": rate,
        "episodes_low": low, "episodes_high": high,
        "run_seconds_low": round(rate * low, 4), "run_seconds_high": round(rate * high, 4),
    }


def show_time(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:,.1f} s"
    if seconds < 7200:
        return f"{seconds / 60:,.1f} min"
    return f"{seconds / 3600:,.1f} h"


def show_axis(values: Any, most: int = 12) -> str:
    """An axis's values, runs of consecutive integers as ranges: 0-29."""
    values = list(values)
    if values and all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        parts, start, prev = [], values[0], values[0]
        for v in values[1:] + [None]:
            if v is not None and v == prev + 1:
                prev = v
                continue
            parts.append(f"{start}-{prev}" if prev != start else f"{start}")
            if v is not None:
                start = prev = v
        text = ", ".join(parts)
    else:
        shown = [f"{v:g}" if isinstance(v, float) else str(v) for v in values[:most]]
        text = ", ".join(shown) + (f", ... ({len(values) - most:,} more)" if len(values) > most else "")
    return text


def report(args: argparse.Namespace) -> int:
    from uarm_tui.sweep.report import check_by, default_by, group_report, print_report
    from uarm_tui.sweep.results import load_rows

    rows = load_rows(args.report)
    if not rows:
        raise UarmError("has no rows yet", args.report)
    by = check_by([c.strip() for c in args.by.split(",") if c.strip()], rows, "--by") if args.by else default_by(rows)
    groups = group_report(rows, by, seed=args.bootstrap_seed, resamples=args.resamples)
    if args.json:
        print_people_json({
            "command": "sweep --report", "results": str(args.report), "by": list(by), "level": 0.95,
            "resamples": args.resamples, "bootstrap_seed": args.bootstrap_seed, "groups": groups,
        })
    else:
        print_report(groups, by, title=str(args.report))
    return 0
