"""Function approximation against tables and against Stable-Baselines3's DQN, measured in one run.

Run:  python bench/bench_deep.py --jobs 2                            (default scene, seeds 0-9)
      python bench/bench_deep.py --scene scenes/wide-features.toml --budget 20000 --jobs 2
      python bench/bench_deep.py --scene scenes/deep.toml --seeds 0 --learners dqn,qlearning-ego
      python bench/bench_deep.py --split-seeds 0,3,7,11 --scene scenes/wide-features.toml --learners dqn

Learners (``--learners``, comma-separated; default ``dqn,sb3-ours,sb3-zoo``):

* ``dqn``, ``linear-q``: ours, on the scene's feature observation;
* ``qlearning-ego``: tabular Q-learning on the same scene with the egocentric
  view (``observation = "egocentric"``; on a fixed-layout scene, the absolute view);
* ``sb3-ours``, ``sb3-zoo``: Stable-Baselines3's DQN (``pip install
  stable-baselines3`` here only) on the same ``PickPlaceEnv``, features and
  discount: with our ``[learn.network]`` settings and epsilon schedule, or with RL
  Zoo's tuned small-task entry (``sb3_anchor.py`` names it and its commit). The
  epsilon each used is read back from SB3 and printed under its row.

Each runs to the stopping rule (SB3: to its first optimal greedy policy) or
``--budget`` episodes. Printed per learner and seed: episodes to the first
optimal greedy policy (on every training layout, walked exactly through the
model, for SB3 with ``predict(deterministic=True)``: after every episode on one
layout, every 100 on several, as our trainer checks), the actions taken
through that episode (environment steps: the other usual measure of sample
efficiency; a run that never got there, all it took), wall time, and with a
held-out split the share of held-out layouts whose greedy episode succeeds (and
is optimal). Then per learner the median over seeds (never counts as infinity)
with its 95 % bootstrap interval. Compare rows of one run, not runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_common import add_cpu_flag, median_interval, pin_to_one_core, where  # noqa: E402

LEARNERS = ("dqn", "linear-q", "qlearning-ego", "sb3-ours", "sb3-zoo")


def load(scene_path: str | None, split_seed: int | None):
    from uarm_tui.learn.config import load_learn
    from uarm_tui.sim.factory import load_scene

    scene = load_scene(scene_path)
    learn = load_learn(scene_path)
    if not scene.features:
        scene = dataclasses.replace(scene, observation="features")
    if split_seed is not None:
        scene = dataclasses.replace(scene, layout=dataclasses.replace(scene.layout, split_seed=split_seed))
    return scene, learn


def ours(scene, learn, agent: str, seed: int, budget: int) -> dict:
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import make_env

    if agent == "qlearning-ego":
        several = scene.layout.random
        scene = dataclasses.replace(scene, observation="egocentric" if several else "absolute")
        agent = "qlearning"
    env = make_env(scene)
    run = TrainingRun(env, RunState(dataclasses.replace(learn, max_episodes=budget), seed, agent))
    run.solve()
    t0 = time.perf_counter()
    through: dict[int, int] = {}  # actions taken through each episode (to read off the first optimal one's)
    for r in run.episodes():
        through[r.episode] = run.progress.steps
    wall = time.perf_counter() - t0
    return {"first_optimal": run.progress.first_optimal, "episodes": run.progress.episodes, "wall_s": wall,
            "held_out": held_out(run, env), "stop": run.stop_reason,
            "steps": through.get(run.progress.first_optimal, run.progress.steps)}


def held_out(run, env) -> tuple[int, int, int] | None:
    """(succeeded, optimal, of) on the held-out layouts, or None without a split."""
    held = list(env.held_out_layouts)
    if not held:
        return None
    results = run.test_layouts(held)
    return sum(r.result.success for r in results), sum(r.optimal for r in results), len(held)


def sb3(scene, learn, config: str, seed: int, budget: int) -> dict:
    from sb3_anchor import greedy_episode, sb3_first_optimal

    from uarm_tui.learn.solver import solve_layouts
    from uarm_tui.learn.stopping import LAYOUT_CHECK_EVERY
    from uarm_tui.sim.factory import make_env

    env = make_env(scene)
    optima = solve_layouts(env)
    several = len(env.layouts) > 1
    out = sb3_first_optimal(env, optima, env.training_layouts, seed, budget, config, learn.network, learn.discount,
                            learn.epsilon_for, check_every=LAYOUT_CHECK_EVERY if several else 1)
    held = None
    if env.held_out_layouts:
        wins = opt = 0
        for k in env.held_out_layouts:
            success, n, total = greedy_episode(out["model"], env, k, scene.max_actions)
            wins += success
            opt += success and n == optima[k].least_actions and total >= optima[k].best_return
        held = (wins, opt, len(env.held_out_layouts))
    stop = "optimal" if out["reached"] else ("step budget" if out["episodes"] < budget else "budget")
    return {"first_optimal": out["episodes"] if out["reached"] else None, "episodes": out["episodes"],
            "wall_s": out["wall_s"], "steps": out["steps"], "held_out": held, "stop": stop, "note": out["epsilon"].summary()}


def measure(task: tuple) -> dict:
    """One learner on one seed (a pool's unit of work: arguments and result are plain data)."""
    scene_path, split, learner, seed, budget, pinned_cpu = task
    if pinned_cpu is not None:
        pin_to_one_core(pinned_cpu)
    scene, learn = load(scene_path, split)
    if learner.startswith("sb3-"):
        try:
            return sb3(scene, learn, learner, seed, budget)
        except ImportError:
            return {"missing": "not installed (pip install stable-baselines3)"}
    return ours(scene, learn, learner, seed, budget)


def step_cost(episodes: int, seed: int) -> str:
    """CPU time per DQN action on the default scene with relative moves and the feature
    view, ``episodes`` episodes (no stopping rule), and a digest of the weights after."""
    import hashlib

    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import make_env, scene_from_mapping

    env = make_env(scene_from_mapping({"observation": "features", "actions": "relative"}))
    run = TrainingRun(env, RunState(LearnConfig(max_episodes=episodes, min_episodes=10**6), seed, "dqn"))
    run.solve()
    t0 = time.process_time()
    for _ in run.episodes():
        pass
    cpu = time.process_time() - t0
    digest = hashlib.sha256(run.values.to_arrays()["online"].tobytes()).hexdigest()[:12]
    return f"dqn step cost: {run.progress.steps:,} actions in {cpu:.2f} s of CPU, {1000 * cpu / run.progress.steps:.2f} ms an action (weights {digest})"


def kernels_cost(episodes: int, repeat: int, cpu: int | None) -> int:
    """The step cost with native and with portable kernels, in alternating fresh processes
    (the variables must be set before torch loads); the ratio of the medians."""
    import os
    import re
    import subprocess

    from uarm_tui.learn.network_config import PORTABLE_ENVIRONMENT

    print(where(pin_to_one_core(cpu)))
    clean = {k: v for k, v in os.environ.items() if k not in PORTABLE_ENVIRONMENT}
    costs: dict[str, list[float]] = {"native": [], "portable": []}
    for _ in range(repeat):
        for name, extra in (("native", {}), ("portable", PORTABLE_ENVIRONMENT)):
            line = subprocess.run([sys.executable, __file__, "--step-cost", str(episodes)] + ([] if cpu is None else ["--cpu", str(cpu)]),
                                  capture_output=True, text=True, env={**clean, **extra}, check=True).stdout.splitlines()[-1]
            costs[name].append(float(re.search(r"([0-9.]+) ms an action", line).group(1)))
            print(f"{name:>9}: {line}", flush=True)
    native, portable = statistics.median(costs["native"]), statistics.median(costs["portable"])
    print(f"portable kernels: {portable:.3f} ms an action against native {native:.3f} (medians of {repeat}): "
          f"{portable / native:.2f}x")
    return 0


def episodes_text(k: int | None) -> str:
    return "never" if k is None else f"{k:,}"


def median_episodes(values: list[int | None]) -> str:
    finite = sorted(float("inf") if v is None else float(v) for v in values)
    m = statistics.median(finite)
    return "never" if m == float("inf") else f"{m:,.0f}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", help="scene file (default: the report's scene, with the feature view)")
    p.add_argument("--seeds", default="0-9", help="seeds, a range or a list (default 0-9)")
    p.add_argument("--split-seeds", default=None, help="held-out split seeds to try (default: the file's)")
    p.add_argument("--learners", default="dqn,sb3-ours,sb3-zoo")
    p.add_argument("--budget", type=int, default=10_000, help="episode budget of every learner (default 10,000)")
    p.add_argument("--jobs", type=int, default=1, help="processes running seeds side by side (episode counts only: "
                   "wall times are then shared cores)")
    p.add_argument("--step-cost", type=int, metavar="EPISODES", help="only time DQN's cost per action over this many episodes")
    p.add_argument("--kernels-cost", type=int, metavar="EPISODES", help="only compare that cost with native and with "
                   "portable kernels ([learn.network] kernels), alternating fresh processes, --repeat pairs")
    p.add_argument("--repeat", type=int, default=5, help="pairs for --kernels-cost (default 5)")
    add_cpu_flag(p)
    args = p.parse_args(argv)
    if args.step_cost:
        print(where(pin_to_one_core(args.cpu)))
        print(step_cost(args.step_cost, 0))
        return 0
    if args.kernels_cost:
        return kernels_cost(args.kernels_cost, args.repeat, args.cpu)
    from uarm_tui.sweep.plan import parse_seeds

    seeds = parse_seeds(args.seeds, None, name="--seeds")
    learners = [x for x in args.learners.split(",") if x]
    unknown = set(learners) - set(LEARNERS)
    if unknown:
        p.error(f"unknown learner {sorted(unknown)[0]} (known: {', '.join(LEARNERS)})")
    splits = [None] if args.split_seeds is None else [int(s) for s in args.split_seeds.split(",")]
    if args.jobs > 1:
        pinned, cpu = "not pinned: %d processes side by side" % args.jobs, None
    else:
        pinned = pin_to_one_core(args.cpu)
        cpu = None
    print(where(pinned))
    print(f"rerun: python bench/bench_deep.py {' '.join(argv if argv is not None else sys.argv[1:])}")
    pool = None
    if args.jobs > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn"))
    try:
        for split in splits:
            title = args.scene or "the default scene"
            print(f"\n{title} (features){'' if split is None else f', split seed {split}'}; budget {args.budget:,} episodes")
            print(f"{'learner':<14} {'seed':>4} {'first optimal':>14} {'episodes':>9} {'actions':>9} {'wall s':>8}  held-out")
            for learner in learners:
                tasks = [(args.scene, split, learner, seed, args.budget, cpu) for seed in seeds]
                results = pool.map(measure, tasks) if pool else map(measure, tasks)
                firsts, actions = [], []
                for seed, r in zip(seeds, results):
                    if "missing" in r:
                        print(f"{learner:<14} {r['missing']}")
                        break
                    firsts.append(r["first_optimal"])
                    actions.append(r["steps"] if r["first_optimal"] is not None else None)
                    h = r["held_out"]
                    held = "-" if h is None else f"{h[0]}/{h[2]} succeed ({100 * h[0] / h[2]:.0f} %), {h[1]} optimal"
                    print(f"{learner:<14} {seed:>4} {episodes_text(r['first_optimal']):>14} {r['episodes']:>9,} "
                          f"{r['steps']:>9,} {r['wall_s']:>8.1f}  {held}", flush=True)
                    if r.get("note"):
                        print(f"{'':<20}{r['note']}")
                if firsts:
                    print(f"{learner:<14} median episodes to optimal: {median_interval(firsts)}", flush=True)
                    print(f"{learner:<14} median actions to optimal: {median_interval(actions)}", flush=True)
    finally:
        if pool:
            pool.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
