"""What Python's cyclic garbage collector costs a tabular run: the same run with it on and off.

Run:  python bench/bench_gc.py                          (wide scene, Q-learning, 20,000 episodes, 3 rounds)
      python bench/bench_gc.py --episodes 5000 --rounds 5

The transition cache holds hundreds of thousands of objects that live all run, and
every full collection walks them all. Each round trains the same seed-0 run twice in
this process, the collector on and then off (``gc.disable``), and prints the CPU of
each; the figure is the median ratio. Pinned to one CPU (bench_common). Nothing in
the product turns the collector off: this measures what doing so would buy.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bench_common import add_cpu_flag, pin_to_one_core, where  # noqa: E402

from uarm_tui.learn.config import load_learn  # noqa: E402
from uarm_tui.learn.run import TrainingRun  # noqa: E402
from uarm_tui.learn.run_state import RunState  # noqa: E402
from uarm_tui.sim.factory import load_scene, make_env  # noqa: E402


def cpu_of_run(scene_path: Path, episodes: int, collector: bool) -> float:
    gc.collect()
    (gc.enable if collector else gc.disable)()
    try:
        learn = dataclasses.replace(load_learn(scene_path), max_episodes=episodes, min_episodes=episodes)
        run = TrainingRun(make_env(load_scene(scene_path)), RunState(learn, 0, "qlearning"))
        run.optimum  # noqa: B018  (solved before the clock starts)
        started = time.process_time()
        for _ in run.episodes():
            pass
        return time.process_time() - started
    finally:
        gc.enable()


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default=str(ROOT / "scenes" / "wide.toml"))
    p.add_argument("--episodes", type=int, default=20_000)
    p.add_argument("--rounds", type=int, default=3)
    add_cpu_flag(p)
    args = p.parse_args()
    print(where(pin_to_one_core(args.cpu)))
    ratios = []
    for r in range(args.rounds):
        on = cpu_of_run(Path(args.scene), args.episodes, True)
        off = cpu_of_run(Path(args.scene), args.episodes, False)
        ratios.append(on / off)
        print(f"round {r + 1}: collector on {on:.2f} s CPU, off {off:.2f} s: {on / off:.3f}x", flush=True)
    print(f"the collector costs {statistics.median(ratios):.3f}x the CPU of the run without it (median of {len(ratios)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
