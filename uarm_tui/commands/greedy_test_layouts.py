"""``uarm-tui test --layouts``: the greedy policy from every start layout of a random scene.

Each layout is one deterministic greedy episode, compared with that layout's
exact optimum (solved here): success rate (with its 95 % Wilson interval),
optimal rate (the layout's own least actions and best return reached), the
successes' actions against the optimum's, and the worst layouts by name
(failures first, then the most extra actions). ``--layouts training`` and
``--layouts held-out`` take the two parts of the scene's held-out split
(``[scene.layout] held_out``); ``all`` (the default) both. On a uniform scene
``all`` is the check sample and ``--layouts N`` draws N other layouts
(``greedy_test_sampled.py``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uarm_tui.width import say

LAYOUT_SETS = ("all", "training", "held-out")
# sim.factory.MAX_SAMPLED_LAYOUTS, repeated so that parsing loads no simulator (a test checks the two agree)
MAX_SAMPLED = 10_000


def layouts_arg(text: str) -> str | int:
    """An argparse ``type``: a named set of layouts, or a number of sampled ones (uniform scenes)."""
    if text in LAYOUT_SETS:
        return text
    try:
        n = int(text, 10)
    except ValueError:
        n = 0
    if not 1 <= n <= MAX_SAMPLED:
        from uarm_tui.settings import show_value

        raise argparse.ArgumentTypeError(
            f"must be all, training, held-out or a number of sampled layouts in [1, {MAX_SAMPLED:,}], got {show_value(text)}"
        )
    return n


def chosen_layouts(env: Any, which: str, where: Path) -> list[int]:
    """The layout indices of ``which`` set, refusing an empty one in one line."""
    from uarm_tui.errors import UarmError

    if which == "all":
        return list(range(len(env.layouts)))
    if which == "held-out" and env.scene.layout.uniform:
        raise UarmError(
            "--layouts held-out: a uniform scene has no held-out split (every training episode is a new layout); "
            "--layouts N tests N layouts drawn with --layout-seed", where,
        )
    picked = list(env.training_layouts if which == "training" else env.held_out_layouts)
    if not picked:
        raise UarmError(
            f"--layouts {which}: the scene has no held-out split (set [scene.layout] held_out, e.g. 0.2)", where
        )
    return picked


def _layout_name(r: Any) -> str:
    """How the report names a layout (the dashboard's pick-from map names them the same way)."""
    from uarm_tui.commands.greedy_test_stats import layout_name

    return layout_name(r)


def report_layouts(args: argparse.Namespace, table_path: Path, loaded: Any, scene: Any, learn: Any) -> int:
    from uarm_tui.commands.common import plural, print_json
    from uarm_tui.commands.greedy_test_sampled import check_sampled_flags, report_sampled
    from uarm_tui.commands.greedy_test_stats import WORST_SHOWN, LayoutsSummary, layout_rows, say_worst, worst_of
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import make_env

    if check_sampled_flags(args, scene, table_path):
        return report_sampled(args, table_path, loaded, scene, learn)
    env = make_env(scene)
    run = TrainingRun(env, RunState(learn, loaded.seed, loaded.agent, loaded.values))
    results = run.test_layouts(chosen_layouts(env, args.layouts, table_path))
    summary = LayoutsSummary.of(results)
    worst = worst_of(results)
    out = {
        "command": "test",
        "table": str(table_path),
        "set": args.layouts,
        "layouts": layout_rows(results),
        **summary.json(),
        "worst": [r.optimum.index for r in worst[:WORST_SHOWN]],
    }
    if args.json:
        print_json(out)
        return 0
    say(f"{table_path}: greedy policy on {plural(summary.n, 'layout')}{_set_name(args.layouts)}: {summary.line()}")
    if not args.quiet:
        say_worst(worst, 4 if scene.layout.uniform else 2)
    return 0


def _set_name(which: str) -> str:
    return "" if which == "all" else f" ({which})"
