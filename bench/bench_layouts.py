"""Random layouts: training to the generalised stopping rule on the wide scene,
beside the fixed default scene, in the same run; and every move checked for
missed contacts.

Run:  python bench/bench_layouts.py                 (wide + default, seeds 0 to 2)
      python bench/bench_layouts.py --quick         (seed 0 only)
      python bench/bench_layouts.py --contacts      (every move of several scenes
                                                     against swept geometry)

For each scene and seed, on one core (pinned where the OS allows it): the time to
solve every layout exactly, then training with the scene's learning settings
(the report's defaults for the fixed scene, ``scenes/wide.toml``'s ``[learn]``
table for the wide one; ``[learn]`` of ``--learn-config`` if given) until the
stopping rule, the episode cap or ``--max-episodes``; beside them the wide
layouts with the report's lattice actions and absolute view, given
``--baseline-episodes``: wall time, episodes, why it stopped,
visited states, the table's size saved (``.npz`` bytes, as ``train`` writes
it) and the share of wall time spent in Pymunk (inside
``World.move``). Goals (issue 11): under 60 s on one core, table under 20 MB.
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT / "tests"))

from bench_common import add_cpu_flag, pin_to_one_core, where  # noqa: E402

from uarm_tui.learn.config import LearnConfig, load_learn  # noqa: E402
from uarm_tui.learn.solver import solve_layouts  # noqa: E402
from uarm_tui.learn.run import TrainingRun  # noqa: E402
from uarm_tui.sim.config import SceneConfig  # noqa: E402
from uarm_tui.sim.factory import load_scene
from uarm_tui.sim.env import PickPlaceEnv  # noqa: E402
from uarm_tui.learn.run_state import RunState


class PhysicsClock:
    """Time spent inside ``World.move`` (every Pymunk call of a move is in it)."""

    def __init__(self, env: PickPlaceEnv) -> None:
        self.seconds = 0.0
        world = env.model.world
        inner = world.move

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0

        world.move = timed  # type: ignore[method-assign]


def table_bytes(trainer: TrainingRun) -> int:
    """The bytes of the table file ``train`` writes (uncompressed ``.npz``: loading
    refuses compressed members), but for its few-hundred-byte manifest."""
    states, values = trainer.values.to_arrays().values()
    buf = io.BytesIO()
    np.savez(buf, states=states, values=values)
    return len(buf.getvalue())


def run(scene: SceneConfig, learn: LearnConfig, seed: int, agent: str = "qlearning") -> dict:
    t0 = time.perf_counter()
    env = PickPlaceEnv(scene)
    clock = PhysicsClock(env)
    t_env = time.perf_counter() - t0
    t1 = time.perf_counter()
    optima = solve_layouts(env)
    t_solve = time.perf_counter() - t1
    trainer = TrainingRun(env, RunState(learn, seed, agent), optima=optima)
    t2 = time.perf_counter()
    results = list(trainer.episodes())
    t_train = time.perf_counter() - t2
    wall = time.perf_counter() - t0
    tested = trainer.test_layouts()
    return {
        "trainer": trainer,
        "layouts": len(env.layouts),
        "env": t_env,
        "solve": t_solve,
        "train": t_train,
        "wall": wall,
        "episodes": len(results),
        "stop": trainer.stop_reason,
        "states": len(trainer.values),
        "bytes": table_bytes(trainer),
        "physics": clock.seconds / wall,
        "optimal": sum(t.optimal for t in tested),
    }


def contacts() -> int:
    """Every move of several scenes against the swept-geometry check of the tests."""
    from test_sim_physics import SCENES, check_moves, every_move

    from uarm_tui.sim.factory import scene_from_mapping

    total_missed = 0
    for name, (table, _) in sorted(SCENES.items()):
        if name == "fine lattice":
            table = {**table, "z_range": [0.0, 0.08], "start": [-0.30, -0.10, 0.08]}  # every move, but fewer
        scene = scene_from_mapping(table)
        t0 = time.perf_counter()
        missed, invented, checked = check_moves(scene, every_move(scene), lambda d: True)
        deepest = max((d for d, _ in missed), default=0.0)
        print(f"{name:>16}: {checked:>9,} moves, {len(missed):,} missed (deepest {deepest * 1000:.3f} mm), "
              f"{len(invented):,} invented, {time.perf_counter() - t0:.1f} s")
        total_missed += len(missed) + len(invented)
    return 1 if total_missed else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="seed 0 only")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--max-episodes", type=int, default=None, help="cap each run (default: the learning settings')")
    p.add_argument("--learn-config", type=Path, default=None, help="a TOML file whose [learn] table to train with")
    p.add_argument("--agent", default="qlearning", help="the learner (as train --agent)")
    p.add_argument("--baseline-episodes", type=int, default=10_000, help="episodes for the report's actions on the wide layouts")
    p.add_argument("--contacts", action="store_true", help="check every move for missed contacts instead")
    add_cpu_flag(p)
    args = p.parse_args(argv)
    print(where(pin_to_one_core(args.cpu)))
    if args.contacts:
        return contacts()
    import dataclasses

    wide_file = ROOT / "scenes" / "wide.toml"
    wide = load_scene(wide_file)
    learn_of = {  # each scene's own [learn] table (the defaults for the report's scene)
        "default (fixed)": LearnConfig(),
        "wide (random)": load_learn(wide_file),
        "wide, lattice, absolute": LearnConfig(max_episodes=args.baseline_episodes, min_episodes=0),
    }
    if args.learn_config:
        learn_of = {name: load_learn(args.learn_config) for name in learn_of}
    if args.max_episodes is not None:
        learn_of = {name: dataclasses.replace(v, max_episodes=args.max_episodes) for name, v in learn_of.items()}
    seeds = [0] if args.quick else args.seeds
    scenes = {
        "default (fixed)": SceneConfig(),
        "wide (random)": wide,
        "wide, lattice, absolute": dataclasses.replace(wide, actions="lattice", observation="absolute", bin_sight=0),
    }
    width = max(len(n) for n in scenes)
    print(f"{'scene':>{width}} {'seed':>4} {'layouts':>7} {'solve s':>8} {'train s':>8} {'wall s':>7} {'episodes':>9} "
          f"{'stop':>14} {'states':>8} {'table KB':>9} {'pymunk':>7} {'optimal':>9}")
    for name, scene in scenes.items():
        for seed in seeds:
            r = run(scene, learn_of[name], seed, args.agent)
            print(f"{name:>{width}} {seed:>4} {r['layouts']:>7} {r['solve']:>8.2f} {r['train']:>8.2f} {r['wall']:>7.2f} "
                  f"{r['episodes']:>9,} {r['stop']:>14} {r['states']:>8,} {r['bytes'] / 1000:>9,.1f} "
                  f"{r['physics']:>7.1%} {r['optimal']:>4}/{r['layouts']:<4}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
