"""``uarm-tui solve``: the exact optimum of the scene, found by searching the simulator.

This is where the stopping rule's "least number of actions" comes from: no
typed constant, a best-first search over the same transitions the learner sees.
"""

from __future__ import annotations

import argparse

from uarm_tui.commands.common import add_config, add_max_actions


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve",
        help="print the shortest successful action sequence and the best return",
        description="Search the simulator for the shortest successful episode (printed one action per line "
        "with its reward) and for the best return of any episode.",
    )
    add_config(p)
    add_max_actions(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of human output")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import time

    from uarm_tui.commands.common import build_scene, print_json, read_config
    from uarm_tui.errors import UarmError
    from uarm_tui.learn.solver import NoSolution, solve
    from uarm_tui.sim.env import PickPlaceEnv

    file_scene, _ = read_config(args.config)
    scene = build_scene(args, file_scene)
    env = PickPlaceEnv(scene)
    t0 = time.perf_counter()
    try:
        opt = solve(env)
    except NoSolution as exc:
        raise UarmError(str(exc), args.config or "the default scene") from None
    wall = time.perf_counter() - t0
    steps = [
        {"step": i, "action": a, "label": env.action_label(a), "reward": r}
        for i, (a, r) in enumerate(zip(opt.actions, opt.rewards), start=1)
    ]
    if args.json:
        print_json({
            "command": "solve",
            "scene_digest": scene.digest(),
            "least_actions": opt.least_actions,
            "shortest_return": opt.shortest_return,
            "best_return": opt.best_return,
            "actions": steps,
            "expanded": opt.expanded,
            "wall_time": round(wall, 4),
        })
        return 0
    width = max(len(s["label"]) for s in steps)
    for s in steps:
        print(f"{s['step']:>3}. {s['label']:<{width}}  {s['reward']:+g}")
    print(f"total: {opt.least_actions} actions, return {opt.shortest_return:+g}")
    print(f"best return of any episode: {opt.best_return:+g}")
    print(f"({opt.expanded} states expanded in {wall:.2f} s)")
    return 0
