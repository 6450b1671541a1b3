"""What recording costs the actor-learners before the first success, measured in one run.

Run:  python bench/bench_actor_records.py                      (scenes/wide.toml, seeds 0-9, 3,000 episodes)
      python bench/bench_actor_records.py --episodes 2000 --seeds 0 1 2

Until a run's first success, ``train`` records every training episode for the
first-success replay, and on the wide scene that is its first few thousand
episodes, most of them 100 actions that fail. Each seed runs the first
``--episodes`` episodes of ``--actors 2 --hogwild`` twice, in alternating order:
``every`` keeps every recorded episode's steps (what an actor-learner sent before:
each built, pickled and unpickled by the parent), ``if-success`` is what ``train``
asks for now (``RECORD_IF_SUCCESS``: a failed episode's steps stay where they were
played). Printed: per seed both wall times and the parent's CPU (it unpickles
what the children send, and plays too), then the median ratio with its 95 %
bootstrap interval. Nothing else should be running.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_common import median_interval, where  # noqa: E402


def timed(scene, learn, seed: int, variant: str) -> tuple[float, float, int]:
    from uarm_tui.learn.episode import RECORD_IF_SUCCESS
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import make_env

    run = TrainingRun(make_env(scene), RunState(learn, seed, "qlearning"))

    def record(k: int) -> "bool | str":
        if variant == "every":
            return True
        return RECORD_IF_SUCCESS if run.progress.first_success is None else False

    t0, c0 = time.perf_counter(), time.process_time()
    try:
        played = sum(1 for _ in run.episodes(record=record))
    finally:
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        run.close()
    return wall, cpu, played


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=str(ROOT / "scenes" / "wide.toml"))
    parser.add_argument("--episodes", type=int, default=3000)
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    args = parser.parse_args()
    from uarm_tui.learn.config import load_learn
    from uarm_tui.sim.factory import load_scene

    scene = load_scene(args.scene)
    learn = dataclasses.replace(load_learn(args.scene), actors=2, actor_mode="hogwild",
                                max_episodes=args.episodes, min_episodes=args.episodes)
    print(where("not pinned: the actor-learners use every core"))
    print(f"{Path(args.scene).name}: the first {args.episodes:,} episodes of --actors 2 --hogwild, recorded as before the first success")
    print(f"{'seed':>4}  {'every s':>8} {'if-success s':>12}  {'parent CPU every':>16} {'if-success':>10}")
    walls, cpus = [], []
    for seed in args.seeds:
        order = ("every", "if-success") if seed % 2 == 0 else ("if-success", "every")
        got = {variant: timed(scene, learn, seed, variant) for variant in order}
        (w_every, c_every, _), (w_if, c_if, _) = got["every"], got["if-success"]
        print(f"{seed:>4}  {w_every:>8.2f} {w_if:>12.2f}  {c_every:>16.2f} {c_if:>10.2f}", flush=True)
        walls.append(w_if / w_every)
        cpus.append(c_if / c_every)
    print(f"wall time, if-success against every: {median_interval(walls, 3)}")
    print(f"parent CPU, if-success against every: {median_interval(cpus, 3)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
