"""``uarm-tui test --layouts N``: the greedy policy on N layouts of a uniform scene it never saw.

The N layouts are drawn with ``--layout-seed`` (default 1; never the scene's
``split_seed``, whose draw is the check sample the stopping rule chose the table
on) by ``sim.factory.sampled_env``; each is solved exactly and played greedily
once, from ``reset(options={"layout": k})``. ``--noise MM,...`` adds the
position-noise curve (``greedy_test_noise.py``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uarm_tui.errors import UarmError
from uarm_tui.width import say

DEFAULT_LAYOUT_SEED = 1


def refuse_flags_without_number(args: argparse.Namespace) -> None:
    """``--layout-seed`` and ``--noise`` only go with ``--layouts N`` (checked before any file is read)."""
    for flag, value in (("--layout-seed", args.layout_seed), ("--noise", args.noise)):
        if value is not None and not isinstance(args.layouts, int):
            raise UarmError(f"{flag} needs --layouts N (a number of sampled layouts of a uniform scene)")


def check_sampled_flags(args: argparse.Namespace, scene: Any, table_path: Path) -> bool:
    """Whether ``--layouts`` is a number (sampled layouts); refuses a number on a
    scene whose layouts are not uniform, and ``--noise`` where the object is not."""
    sampled = isinstance(args.layouts, int)
    where = args.config or table_path
    if sampled and not scene.layout.uniform:
        raise UarmError(
            f"--layouts {args.layouts}: sampled layouts need a uniform scene ([scene.layout] object or bin = "
            '"uniform"); this scene\'s layouts are a fixed set: --layouts all', where,
        )
    if args.noise is not None and scene.layout.object != "uniform":
        raise UarmError('--noise needs [scene.layout] object = "uniform" (the policy is told a continuous position)', where)
    return sampled


def layout_seed(args: argparse.Namespace, scene: Any) -> int:
    seed = DEFAULT_LAYOUT_SEED if args.layout_seed is None else args.layout_seed
    if seed == scene.layout.split_seed:
        raise UarmError(
            f"--layout-seed {seed} is the scene's [scene.layout] split_seed: those layouts are the check sample the "
            "stopping rule chose the table on; give another --layout-seed"
        )
    return seed


def report_sampled(args: argparse.Namespace, table_path: Path, loaded: Any, scene: Any, learn: Any) -> int:
    import sys

    from uarm_tui.commands.common import plural, print_json
    from uarm_tui.commands.greedy_test_noise import noise_curve
    from uarm_tui.commands.greedy_test_stats import WORST_SHOWN, LayoutsSummary, layout_rows, say_worst, worst_of
    from uarm_tui.commands.solve_progress import SolverStatus
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import sampled_env

    seed = layout_seed(args, scene)
    try:
        env = sampled_env(scene, args.layouts, seed)
    except ValueError as exc:
        raise UarmError(str(exc), args.config or table_path) from None
    run = TrainingRun(env, RunState(learn, loaded.seed, loaded.agent, loaded.values))
    with SolverStatus(not (args.quiet or args.json) and sys.stderr.isatty(), "solving the sampled layouts") as status:
        run.solve(progress=status)  # each layout's optimum (about 3 ms each), with a status line on a terminal
    results = run.test_layouts()
    summary = LayoutsSummary.of(results)
    worst = worst_of(results)
    levels = noise_curve(run, args.noise, seed) if args.noise else []
    curve = [(level, LayoutsSummary.of(level.results)) for level in levels]
    out = {
        "command": "test",
        "table": str(table_path),
        "set": "sampled",
        "count": summary.n,
        "layout_seed": seed,
        "layouts": layout_rows(results),
        **summary.json(),
        "worst": [r.optimum.index for r in worst[:WORST_SHOWN]],
        "noise": [
            {"mm": level.mm, "successes": s.successes, **s.json(), "clipped": level.clipped} for level, s in curve
        ] if args.noise else None,
    }
    if args.json:
        print_json(out)
        return 0
    say(f"{table_path}: greedy policy on {plural(summary.n, 'sampled layout')} (--layout-seed {seed}): {summary.line()}")
    if args.quiet:
        if curve:
            say("position noise: " + ", ".join(f"{level.mm:g} mm {s.success_words()}" for level, s in curve))
        return 0
    say_worst(worst, 4)
    if curve:
        say("position noise (the policy told the object r mm from where it stands):")
        for level, s in curve:
            note = f" ({plural(level.clipped, 'told position')} clipped to the object's range)" if level.clipped else ""
            say(f"  {level.mm:g} mm: {s.success_words()}, {s.optimal:,} optimal{note}")
    return 0
