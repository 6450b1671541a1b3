"""The learner race on the default scene: how many episodes each learner needs.

Run:  python bench/bench_learners.py                  (30 seeds, every learner; a few minutes)
      python bench/bench_learners.py --seeds 5 --agents qlearning,prioritized-sweeping
      python bench/bench_learners.py --config scenes/wide.toml --seeds 5 --agents prioritized-sweeping

Every learner runs with its default settings (``LearnConfig()``, or the
``[learn]`` table of ``--config``, whose ``[scene]`` replaces the default scene) on seeds
0..N-1, serially in one process, to the stopping rule or ``max_episodes``.
Printed per learner:

* the median episodes to the first optimal greedy policy (the trainer checks
  the greedy policy after every episode), with a 95 % bootstrap confidence
  interval of the median (percentile method, seeded resampling), and the
  ratio to Q-learning's median measured in the same run: the goal is a best
  learner at <= 0.2;
* the median episodes to the stopping rule;
* wall and CPU time per run (median and worst): the goal is every run of the
  best learner under 1 s. The transition cache is warmed first (by computing
  Q*, which visits every reachable pair), so every learner pays the learning
  cost only and none the one-off physics; that cold cost is printed once;
* how many seeds reached an optimal greedy policy at all, and the median
  distance max |Q - Q*| along the final greedy path.

A run that never reached the optimum counts as infinitely many episodes in the
median (so a median can be "never").
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

GOAL_RATIO = 0.2
GOAL_RUN_S = 1.0
REFERENCE = "qlearning"


def bootstrap_median_ci(values: list[float], resamples: int, seed: int) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the median (inf stays inf)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    data = np.array(values, dtype=np.float64)
    picks = rng.integers(0, len(data), size=(resamples, len(data)))
    medians = np.median(data[picks], axis=1)
    # no interpolation between order statistics: an infinite one stays infinite, never NaN
    lo, hi = np.quantile(medians, [0.025, 0.975], method="inverted_cdf")
    return float(lo), float(hi)


def episodes_text(x: float) -> str:
    return "never" if math.isinf(x) else f"{x:,.0f}" if float(x).is_integer() else f"{x:,.1f}"


def run(agent: str, seeds: range, env, config, optimum, optima, qstar) -> dict:
    from uarm_tui.learn.qstar import distance
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.learn.run import TrainingRun

    first, stops, walls, cpus, dists, reached = [], [], [], [], [], 0
    for seed in seeds:
        w0, c0 = time.perf_counter(), time.process_time()
        trainer = TrainingRun(env, RunState(config, seed, agent), optimum=optimum, optima=optima)
        for _ in trainer.episodes():
            pass
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
        p = trainer.progress
        first.append(float(p.first_optimal) if p.first_optimal is not None else math.inf)
        reached += p.first_optimal is not None
        stops.append(float(p.episodes) if trainer.stopped_by_rule else math.inf)
        dists.append(distance(trainer.values, env, config.discount, qstar) if qstar is not None else math.nan)
    return {"first": first, "stops": stops, "walls": walls, "cpus": cpus, "dists": dists, "reached": reached}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=30, help="seeds 0..N-1 (default 30)")
    ap.add_argument("--agents", default=None, help="comma-separated learners (default: all; qlearning is always run)")
    ap.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (default 2,000)")
    ap.add_argument("--config", default=None, help="a TOML file: its [scene] and [learn] replace the defaults")
    args = ap.parse_args()

    from uarm_tui.learn.agents import learner_names
    from uarm_tui.learn.config import load_learn

    AGENTS = learner_names()
    from uarm_tui.learn.qstar import QStar
    from uarm_tui.learn.solver import solve
    from uarm_tui.sim.factory import load_scene
    from uarm_tui.sim.env import PickPlaceEnv

    agents = list(AGENTS) if args.agents is None else [a.strip() for a in args.agents.split(",") if a.strip()]
    unknown = [a for a in agents if a not in AGENTS]
    if unknown:
        ap.error(f"unknown learner {unknown[0]} (known: {', '.join(AGENTS)})")
    if REFERENCE in agents:
        agents.remove(REFERENCE)
    agents.insert(0, REFERENCE)
    seeds = range(args.seeds)

    env = PickPlaceEnv(load_scene(args.config))
    config = load_learn(args.config)
    name = args.config or "default scene"
    t0 = time.perf_counter()
    if len(env.layouts) == 1:  # Q* is of one start state; random layouts get the trainer's optima only
        optimum, optima = solve(env), None
        qstar = QStar.compute(env, config.discount)
        print(f"{name}: optimum {optimum.least_actions} actions, return {optimum.best_return:+g}; Q* over "
              f"{len(qstar.index):,} reachable states in {time.perf_counter() - t0:.1f} s (cold physics, paid once here)")
    else:
        from uarm_tui.learn.run_state import RunState
        from uarm_tui.learn.run import TrainingRun

        optimum, qstar = None, None
        optima = TrainingRun(env, RunState(config, 0)).optima  # solved once here, handed to every run
        print(f"{name}: {len(env.layouts)} layouts solved in {time.perf_counter() - t0:.1f} s; no Q* (one start state only)")
    print(f"{len(seeds)} seeds, {'default settings per learner' if args.config is None else 'its [learn] settings'}, serial, one process\n")

    results = {}
    for agent in agents:
        t = time.perf_counter()
        results[agent] = run(agent, seeds, env, config, optimum, optima, qstar)
        print(f"  {agent}: {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)

    ref = statistics.median(results[REFERENCE]["first"])
    head = (f"{'learner':<22}{'first optimal (median, 95% CI)':>34}{'ratio':>8}{'stop (median)':>15}"
            f"{'wall/run med, max':>20}{'cpu/run max':>13}{'reached':>9}{'|Q-Q*| med':>12}")
    print(head)
    print("-" * len(head))
    for i, agent in enumerate(agents):
        r = results[agent]
        med = statistics.median(r["first"])
        lo, hi = bootstrap_median_ci(r["first"], args.resamples, seed=1000 + i)
        ratio = med / ref if math.isfinite(med) and math.isfinite(ref) and ref > 0 else math.inf
        ci = f"{episodes_text(med)} [{episodes_text(lo)}, {episodes_text(hi)}]"
        wall = f"{statistics.median(r['walls']):.2f}, {max(r['walls']):.2f} s"
        print(f"{agent:<22}{ci:>34}{'never' if math.isinf(ratio) else f'{ratio:.2f}':>8}"
              f"{episodes_text(statistics.median(r['stops'])):>15}{wall:>20}{max(r['cpus']):>11.2f} s"
              f"{r['reached']:>6}/{len(seeds)}{statistics.median(r['dists']):>12.3g}")

    print(f"\ngoal: a learner at <= {GOAL_RATIO:g} x Q-learning's median episodes to the first optimal greedy policy,"
          f" every run under {GOAL_RUN_S:g} s")
    for agent in agents[1:]:
        r = results[agent]
        med = statistics.median(r["first"])
        if not (math.isfinite(med) and math.isfinite(ref)) or med / ref > GOAL_RATIO:
            continue
        wall, cpu = max(r["walls"]), max(r["cpus"])
        print(f"  {agent}: {med / ref:.2f} x; slowest run {wall:.2f} s wall, {cpu:.2f} s CPU: "
              f"{'met' if wall < GOAL_RUN_S else 'met on CPU time (wall includes other jobs)' if cpu < GOAL_RUN_S else 'too slow'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
