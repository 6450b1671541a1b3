"""The bounded transition cache: what ``SceneModel.cache_limit`` costs in time and saves in memory.

Run:  python bench/bench_cache_limit.py                                   (wide scene, Q-learning, seeds 0-2)
      python bench/bench_cache_limit.py --scene scenes/deep.toml --agent dqn --episodes 6000 --seeds 3

Each run is a fresh process (so its peak resident memory is its own) training to
the stopping rule (or ``--episodes``), with the cache unbounded and with the limits
given, one after another per seed; the ratios are against the unbounded run of the
same seed, measured just before. Pinned to one CPU (bench_common).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bench_common import add_cpu_flag, pin_to_one_core, where  # noqa: E402

UNBOUNDED = 10**12

RUN = r"""
import dataclasses, json, resource, sys, time
from uarm_tui.learn.config import load_learn
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.sim.factory import load_scene, make_env
scene_path, agent, seed, episodes, limit = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
learn = load_learn(scene_path)
if episodes:
    learn = dataclasses.replace(learn, max_episodes=episodes, min_episodes=episodes)
env = make_env(load_scene(scene_path))
env.model.cache_limit = limit
run = TrainingRun(env, RunState(learn, seed, agent))
run.optimum
t0, c0 = time.perf_counter(), time.process_time()
for _ in run.episodes():
    pass
print(json.dumps({"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0, "episodes": run.progress.episodes,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, "evicted": env.model.evicted,
                  "kept": env.model.cache_size, "simulated": env.simulated_count}))
"""


def one(args: argparse.Namespace, seed: int, limit: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", RUN, str(args.scene), args.agent, str(seed), str(args.episodes), str(limit)],
        capture_output=True, text=True, check=True, cwd=ROOT,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default=str(ROOT / "scenes" / "wide.toml"))
    p.add_argument("--agent", default="qlearning")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=0, help="a fixed budget (0: to the stopping rule)")
    p.add_argument("--limits", type=int, nargs="+", default=[400_000, 200_000])
    add_cpu_flag(p)
    args = p.parse_args()
    print(where(pin_to_one_core(args.cpu) + "; each run a fresh process"))
    ratios: dict[int, list[float]] = {limit: [] for limit in args.limits}
    for seed in args.seeds:
        base = one(args, seed, UNBOUNDED)
        print(f"seed {seed} unbounded: {base['cpu']:.1f} s CPU, {base['episodes']:,} episodes, "
              f"{base['rss_mb']:.0f} MB peak, {base['kept']:,} transitions kept", flush=True)
        for limit in args.limits:
            r = one(args, seed, limit)
            ratios[limit].append(r["cpu"] / base["cpu"])
            same = "same run" if r["episodes"] == base["episodes"] and r["simulated"] == base["simulated"] else "DIFFERENT RUN"
            print(f"seed {seed} limit {limit:,}: {r['cpu']:.1f} s CPU ({r['cpu'] / base['cpu']:.3f}x), "
                  f"{r['rss_mb']:.0f} MB peak ({r['rss_mb'] / base['rss_mb']:.2f}x), {r['evicted']:,} evicted, {same}", flush=True)
    for limit, xs in ratios.items():
        print(f"limit {limit:,}: median CPU {statistics.median(xs):.3f}x the unbounded cache's ({', '.join(f'{x:.3f}' for x in xs)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
