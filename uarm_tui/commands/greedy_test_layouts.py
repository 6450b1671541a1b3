"""``uarm-tui test --layouts``: the greedy policy from every start layout of a random scene.

Each layout is one deterministic greedy episode, compared with that layout's
exact optimum (solved here): success rate, optimal rate (the layout's own least
actions and best return reached), mean extra actions over the successes, and
the worst layouts by name (failures first, then the most extra actions).
``--layouts training`` and ``--layouts held-out`` take the two parts of the
scene's held-out split (``[scene.layout] held_out``); ``all`` (the default) both.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any
from uarm_tui.width import say

WORST_SHOWN = 5


def chosen_layouts(env: Any, which: str, where: Path) -> list[int]:
    """The layout indices of ``which`` set, refusing an empty one in one line."""
    from uarm_tui.errors import UarmError

    if which == "all":
        return list(range(len(env.layouts)))
    picked = list(env.training_layouts if which == "training" else env.held_out_layouts)
    if not picked:
        raise UarmError(
            f"--layouts {which}: the scene has no held-out split (set [scene.layout] held_out, e.g. 0.2)", where
        )
    return picked


def _where(xy: Any) -> str:
    return f"({xy[0]:.2f}, {xy[1]:.2f})"


def _layout_name(r: Any) -> str:
    o = r.optimum
    return f"layout {o.index}: object {_where(o.object)}, bin {_where(o.bin)}"


def report_layouts(args: argparse.Namespace, table_path: Path, loaded: Any, scene: Any, learn: Any) -> int:
    from uarm_tui.commands.common import plural, print_json
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import make_env

    env = make_env(scene)
    run = TrainingRun(env, RunState(learn, loaded.seed, loaded.agent, loaded.values))
    results = run.test_layouts(chosen_layouts(env, args.layouts, table_path))
    n = len(results)
    successes = [r for r in results if r.result.success]
    optimal = sum(r.optimal for r in results)
    extra = [r.extra_actions for r in successes]
    mean_extra = sum(extra) / len(extra) if extra else None  # type: ignore[arg-type]
    worst = sorted(
        (r for r in results if not r.optimal),
        key=lambda r: (r.result.success, -(r.extra_actions or 0), r.optimum.index),
    )
    rows = [
        {
            "index": r.optimum.index, "object": list(r.optimum.object), "bin": list(r.optimum.bin),
            "success": r.result.success, "actions": r.result.actions, "return": r.result.reward,
            "least_actions": r.optimum.least_actions, "best_return": r.optimum.best_return, "optimal": r.optimal,
        }
        for r in results
    ]
    out = {
        "command": "test",
        "table": str(table_path),
        "set": args.layouts,
        "layouts": rows,
        "success_rate": len(successes) / n,
        "optimal_rate": optimal / n,
        "mean_extra_actions": mean_extra,
        "worst": [r.optimum.index for r in worst[:WORST_SHOWN]],
    }
    if args.json:
        print_json(out)
        return 0
    line = (
        f"{table_path}: greedy policy on {plural(n, 'layout')}{_set_name(args.layouts)}: {len(successes)}/{n} succeed ({out['success_rate']:.0%}), "
        f"{optimal}/{n} optimal ({out['optimal_rate']:.0%})"
        + (f", {mean_extra:.2f} extra actions on average" if mean_extra is not None else "")
    )
    say(line)
    if args.quiet:
        return 0
    for r in worst[:WORST_SHOWN]:
        what = (
            f"{plural(r.extra_actions or 0, 'extra action')} "
            f"({r.result.actions} vs {r.optimum.least_actions})" if r.result.success
            else f"{r.result.outcome} after {r.result.actions} actions"
        )
        say(f"  worst: {_layout_name(r)}: {what}")
    return 0


def _set_name(which: str) -> str:
    return "" if which == "all" else f" ({which})"
