"""``uarm-tui solve``: the exact optimum of the scene, found by searching the simulator.

This is where the stopping rule's "least number of actions" comes from: no
typed constant, a best-first search over the same transitions the learner sees.
With ``--layouts`` every start layout of a random scene is solved, once each.
"""

from __future__ import annotations

import argparse
from typing import Any

from uarm_tui.commands.common import add_config, add_max_actions
from uarm_tui.numbers import plural, signed, value
from uarm_tui.width import say


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve",
        help="print the shortest successful action sequence and the best return",
        description="Search the simulator for the shortest successful episode (printed one action per line "
        "with its reward) and for the best return of any episode. In a scene with random layouts this "
        "solves layout 0 unless --layouts is given. A status line on stderr (when it is a terminal) shows "
        "the search's progress.",
    )
    add_config(p)
    add_max_actions(p)
    p.add_argument(
        "--layouts",
        action="store_true",
        help="solve every start layout of the scene ([scene.layout]): a table of layout, object, bin, "
        "least actions and best return, and how many layouts need each number of actions",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of human output")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import time

    from uarm_tui.commands.common import build_scene, print_json, read_config
    from uarm_tui.commands.solve_progress import SolverStatus
    from uarm_tui.errors import UarmError
    from uarm_tui.learn.solver import NoSolution, solve, solve_layouts
    from uarm_tui.sim.env import PickPlaceEnv

    file_scene, _ = read_config(args.config)
    scene = build_scene(args, file_scene)
    where = args.config or "the default scene"
    try:
        env = PickPlaceEnv(scene)
    except UarmError as exc:
        raise UarmError(exc.problem, where) from None
    t0 = time.perf_counter()
    try:
        with SolverStatus(None if not args.json else False) as status:
            if args.layouts:
                results = solve_layouts(env, progress=status)
            else:
                opt = solve(env, layout=0, progress=status)
    except NoSolution as exc:
        raise UarmError(exc.problem, where) from None
    wall = time.perf_counter() - t0
    if args.layouts:
        return _print_layouts(args, scene, results, wall)
    steps = [
        {"step": i, "action": a, "label": env.action_label(a), "reward": r}
        for i, (a, r) in enumerate(zip(opt.actions, opt.rewards), start=1)
    ]
    travel_steps, travel_m = _travel(env, opt.actions)
    if args.json:
        print_json({
            "command": "solve",
            "scene_digest": scene.digest(),
            "least_actions": opt.least_actions,
            "shortest_return": opt.shortest_return,
            "best_return": opt.best_return,
            "actions": steps,
            "travel_steps": travel_steps,
            "travel_steps_m": travel_steps * scene.step,
            "travel_m": travel_m,
            "expanded": opt.expanded,
            "wall_time": round(wall, 4),
        })
        return 0
    if len(env.layouts) > 1:
        lay = env.layouts[0]
        say(f"layout 0 of {len(env.layouts):,}: object at {_xy(lay['object'])}, bin at {_xy(lay['bin'])} "
              "(--layouts solves them all)")
    width = max(len(s["label"]) for s in steps)
    for s in steps:
        print(f"{s['step']:>3}. {s['label']:<{width}}  {signed(s['reward'])}")
    print(f"total: {plural(opt.least_actions, 'action')}, return {signed(opt.shortest_return)}")
    print(f"best return of any episode: {signed(opt.best_return)}")
    say(f"gripper path: {travel_m:.3f} m, each move in a straight line; along the axes "
          f"{plural(travel_steps, 'lattice step')} of {value(scene.step)} m ({value(travel_steps * scene.step)} m)")
    print(f"({opt.expanded:,} states expanded in {wall:.2f} s)")
    return 0


def _travel(env: Any, actions: Any) -> tuple[int, float]:
    """How far the gripper goes along the optimum, replayed through the environment:
    lattice steps summed over the axes (14 for the default scene: 0.28 m), and the
    path's length in metres, each move a straight line (0.252 m)."""
    import math

    lat = env.lattice
    env.reset(options={"layout": 0} if len(env.layouts) > 1 else None)
    at = lat.cell_indices(env.state.gripper)
    steps, metres = 0, 0.0
    for a in actions:
        env.step(a)
        nxt = lat.cell_indices(env.state.gripper)
        steps += sum(abs(i - j) for i, j in zip(at, nxt))
        metres += math.dist(lat.point(*at), lat.point(*nxt))
        at = nxt
    return steps, metres


def _xy(p: Any) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f})"


def _print_layouts(args: argparse.Namespace, scene: Any, results: Any, wall: float) -> int:
    import collections

    from uarm_tui.commands.common import print_json

    rows = [
        {"index": r.index, "object": list(r.object), "bin": list(r.bin), "least_actions": r.least_actions,
         "best_return": r.best_return}
        for r in results
    ]
    lengths = collections.Counter(r.least_actions for r in results)
    if args.json:
        print_json({
            "command": "solve",
            "scene_digest": scene.digest(),
            "layout_mode": {"object": scene.layout.object, "bin": scene.layout.bin},
            "layouts": rows,
            "least_actions": {str(k): lengths[k] for k in sorted(lengths)},
            "expanded": sum(r.optimum.expanded for r in results),
            "wall_time": round(wall, 4),
        })
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{plural(len(rows), 'layout')} "
                  f"(object {scene.layout.object}, bin {scene.layout.bin})", title_justify="left")
    for name, justify in (("layout", "right"), ("object", "left"), ("bin", "left"), ("least actions", "right"),
                          ("best return", "right")):
        table.add_column(name, justify=justify)  # type: ignore[arg-type]
    for r in results:
        table.add_row(f"{r.index:,}", _xy(r.object), _xy(r.bin), f"{r.least_actions}", signed(r.best_return))
    console = Console(highlight=False)
    console.print(table)
    spread = ", ".join(f"{lengths[k]:,} in {plural(k, 'action')}" for k in sorted(lengths))
    console.print(f"optimal lengths: {spread}")
    console.print(f"({sum(r.optimum.expanded for r in results):,} states expanded in {wall:.2f} s)")
    return 0
