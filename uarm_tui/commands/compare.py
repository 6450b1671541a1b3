"""``uarm-tui compare``: race learners on the same scene, settings and seeds.

A sweep with a preset grid (the agents x the seeds, one scene and one set of
learning settings from ``--config``), run by the sweep engine on local workers
or Ray, then the sweep report per agent: the median and 95 % bootstrap interval
of the episodes to the first optimal greedy policy, of the episodes to the
stopping rule and of the wall time per run, and how many seeds reached the
optimum. Writes ``DIR/compare.csv`` (one row per run, the results.csv columns),
``DIR/curves/KEY.npz`` (each run's per-episode curves, so that a rerun of the
same race after Ctrl-C resumes it and still draws every run) and, with
matplotlib, ``DIR/compare.png`` and ``DIR/compare.svg`` (docs/sweeps.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uarm_tui.commands.common import add_actor_flags, add_config, add_episodes
from uarm_tui.commands.sweep import add_executor_flags, add_report_flags
from uarm_tui.errors import UarmError
from uarm_tui.width import say

DEFAULT_SEEDS = "0-29"
CSV_NAME = "compare.csv"
FIGURE_STEM = "compare"
FIGURES = ("first_optimal", "rule_episodes", "wall_time")


def register(sub: argparse._SubParsersAction) -> None:
    from uarm_tui.learn.agents import function_learners, tabular_learners

    p = sub.add_parser(
        "compare",
        help="race learners on the same seeds: median and 95 %% CI of episodes to the optimum, curves",
        description="Train every agent on every seed (a sweep with a preset grid), then print per agent the median "
        "and 95 % bootstrap confidence interval of the episodes to the first optimal greedy policy, the episodes to "
        "the stopping rule and the wall time per run, and how many seeds reached the optimum. Writes DIR/compare.csv "
        "and, with matplotlib, DIR/compare.png and DIR/compare.svg.",
    )
    p.add_argument("--agents", metavar="A,B,...",
                   help=f"comma-separated agents (default: every one that reads the scene's observation: "
                   f"{', '.join(tabular_learners())}, or with observation = \"features\" {', '.join(function_learners())})")
    p.add_argument("--seeds", default=DEFAULT_SEEDS, metavar="SEEDS", help=f"seeds: a range such as 0-29, or a list 0,3,7 (default {DEFAULT_SEEDS})")
    add_config(p)
    add_episodes(p, "episode budget per run (default: until the stopping rule or max_episodes)")
    p.add_argument("--out", type=Path, default=Path("compare"), metavar="DIR", help="where compare.csv, .png and .svg go (default compare/)")
    p.add_argument("--force", action="store_true", help="discard an existing race in DIR (its rows, curves and figures) "
                   "and start again; without it, a rerun of the same race resumes it")
    add_executor_flags(p)
    add_actor_flags(p, ray=False)  # --ray is the executor here: each run's actors are local processes of its worker
    g = p.add_argument_group("report")
    add_report_flags(g)
    o = p.add_mutually_exclusive_group()
    o.add_argument("--json", action="store_true", help="print one JSON object on stdout (every number of the table) instead of the table")
    o.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from uarm_tui.commands.common import build_learn, build_scene, read_config, resolve_episodes
    from uarm_tui.commands.sweep import close_executor, most_actors, print_people_json, start_executor
    from uarm_tui.learn.agents import learner_names, learners_for
    from uarm_tui.sweep.engine import SweepLatch, run_sweep, stdout_to_stderr
    from uarm_tui.sweep.figures import PLOT_INSTALL, have_matplotlib
    from uarm_tui.sweep.plan import parse_agents, parse_seeds, preset, with_outputs
    from uarm_tui.sweep.report import group_report, print_report
    from uarm_tui.sweep.results import load_rows

    file_scene, file_learn = read_config(args.config)
    scene = build_scene(args, file_scene)
    agents = parse_agents(args.agents, learner_names(), None, name="--agents") if args.agents is not None else learners_for(scene.features)
    seeds = parse_seeds(args.seeds, None, name="--seeds")
    learn = build_learn(args, file_learn)
    plan = preset(agents, seeds, scene, learn, resolve_episodes(args))
    runs = with_outputs(plan.runs, None, keep_curves=True)

    with stdout_to_stderr():
        executor = start_executor(args, len(runs), most_actors(runs))  # before any file: "--ray needs Ray" comes first
        try:
            results, curves_dir = open_race(args.out, runs, args.force)
            if results.keys:
                say(f"uarm-tui: resuming the race in {args.out}: {len(results.keys):,} of {len(runs):,} runs already done",
                      file=sys.stderr)
            show = not (args.json or args.quiet) and sys.stderr.isatty()
            with SweepLatch(quiet=args.json) as stop:
                outcome = run_sweep(runs, results, executor, stop, show_progress=show,
                                    on_outcome=lambda r, o: save_outcome_curves(curves_dir, r, o))
        finally:
            close_executor(executor)
    csv_path = results.path
    rows = load_rows(csv_path)
    table = group_report(rows, ("agent",), seed=args.bootstrap_seed, resamples=args.resamples, figures=FIGURES)
    table.sort(key=lambda entry: agents.index(entry["group"]["agent"]))  # the order the user gave
    figures: list[str] = []
    plot_note = None
    if outcome.interrupted:
        plot_note = "interrupted: no figures yet (rerun the same command to complete the race and draw them)"
    elif not have_matplotlib():
        plot_note = f"figures: {PLOT_INSTALL} (matplotlib) to get {FIGURE_STEM}.png and {FIGURE_STEM}.svg"
    else:
        figures = [str(p) for p in draw(runs, rows, curves_dir, agents, table, args.out)]
    if args.json:
        print_people_json({
            "command": "compare", "agents": list(agents), "seeds": list(seeds), "scene_digest": scene.digest(),
            "learn": learn.to_dict(), "budget": plan.runs[0].budget if plan.runs else None,
            "csv": str(csv_path), "figures": figures, "note": plot_note,
            "runs": outcome.done, "already_done": outcome.skipped, "failed": outcome.failed,
            "interrupted": outcome.interrupted, "cluster": getattr(executor, "cluster", None) or None,
            "wall_time": round(outcome.wall_time, 4), "level": 0.95, "resamples": args.resamples,
            "bootstrap_seed": args.bootstrap_seed, "table": table,
        })
    else:
        print_report(table, ("agent",), FIGURES, title=f"compare ({len(seeds):,} seeds)")
        say(f"runs: {csv_path}" + (f"; figures: {', '.join(figures)}" if figures else ""))
        if plot_note:
            say(plot_note)
    return 130 if outcome.interrupted else 0


def open_race(out_dir: Path, runs: Any, force: bool) -> tuple[Any, Path]:
    """The race's results file, locked: a new one, the same race resumed (its rows kept,
    those whose curves are missing redone), or with ``force`` an emptied one. A file of
    another race (a key that is not one of these runs) is refused and left as it is."""
    import os

    from uarm_tui.atomic import ensure_dir
    from uarm_tui.sweep.curves import CURVES_DIR, curves_path
    from uarm_tui.sweep.results import BUSY, OK, ResultsFile, uses_actors

    out = ensure_dir(out_dir)
    csv_path = out / CSV_NAME
    curves_dir = ensure_dir(out / CURVES_DIR)
    keys = {r.key for r in runs}

    def drop(row: Any) -> bool:
        if force:
            return True
        if row["key"] not in keys:
            raise UarmError("holds the runs of another race (other agents, seeds or settings): pass --force to "
                            "replace it, or choose another --out", csv_path)
        return row["status"] == OK and not curves_path(curves_dir, row["key"]).exists()

    try:
        results = ResultsFile(csv_path, drop=drop, actors=uses_actors(runs))
    except UarmError as exc:
        if not force or exc.problem == BUSY or not os.path.lexists(csv_path):
            raise
        os.unlink(csv_path)  # --force over a file this version cannot read (damaged, or an older version's)
        results = ResultsFile(csv_path, actors=uses_actors(runs))
    if force or results.keys != keys:  # figures of an older or unfinished race: redrawn at the end
        for stale in [out / f"{FIGURE_STEM}.png", out / f"{FIGURE_STEM}.svg"] + (
                [curves_path(curves_dir, k) for k in keys] if force else []):
            if os.path.lexists(stale):
                os.unlink(stale)
    return results, curves_dir


def save_outcome_curves(curves_dir: Path, run: Any, outcome: Any) -> None:
    from uarm_tui.sweep.curves import save_curves

    if outcome.curves is not None:
        save_curves(curves_dir, run.key, outcome.curves)


def draw(runs: Any, rows: Any, curves_dir: Path, agents: Any, table: Any, out: Path) -> list[Path]:
    from uarm_tui.sweep.curves import load_curves
    from uarm_tui.sweep.figures import draw_compare, save_figure
    from uarm_tui.sweep.results import OK

    ok = {r["key"] for r in rows if r["status"] == OK}
    per_agent: dict[str, list[Any]] = {a: [] for a in agents}
    seeds: dict[str, list[int]] = {a: [] for a in agents}
    for run in runs:  # grid order: by agent, then seed
        if run.key in ok:
            per_agent[run.agent].append(load_curves(curves_dir, run.key))
            seeds[run.agent].append(run.seed)
    entries = {entry["group"]["agent"]: entry for entry in table}
    return save_figure(draw_compare(agents, per_agent, seeds, entries), Path(out) / FIGURE_STEM)
