"""Function approximation against tables and against Stable-Baselines3's DQN, measured in one run.

Run:  python bench/bench_deep.py                                   (default scene, seeds 0-4)
      python bench/bench_deep.py --scene scenes/wide-features.toml --seeds 0-2 --budget 20000
      python bench/bench_deep.py --scene scenes/deep.toml --seeds 0 --learners dqn,qlearning-ego
      python bench/bench_deep.py --split-seeds 0,3,7,11 --scene scenes/wide-features.toml --learners dqn

Learners (``--learners``, comma-separated):

* ``dqn``, ``linear-q``: ours, on the scene's feature observation;
* ``qlearning-ego``: tabular Q-learning on the same scene with the egocentric
  view (``observation = "egocentric"``; on a fixed-layout scene, the absolute view);
* ``sb3-dqn``: Stable-Baselines3's DQN (``pip install stable-baselines3`` in the
  benchmark's environment; never a dependency of the package) on the same
  ``PickPlaceEnv`` and features, with our ``[learn.network]`` sizes, buffer, batch,
  target period, learning rate, discount and epsilon, and the same episode budget.

Each runs to the stopping rule or ``--budget`` episodes. Printed per learner
and seed: episodes to the first optimal greedy policy (on every training
layout, checked exactly through the model as the trainer does: after every
episode on one layout, every 100 on several), wall time, and on a scene with a
held-out split the share of held-out layouts whose greedy episode succeeds (and
is optimal). Then the median over seeds (a seed that never got there counts as
never). The reference is whatever ran in this process: compare rows, not runs.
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

from bench_common import add_cpu_flag, pin_to_one_core, where  # noqa: E402

LEARNERS = ("dqn", "linear-q", "qlearning-ego", "sb3-dqn")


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
    for _ in run.episodes():
        pass
    wall = time.perf_counter() - t0
    return {"first_optimal": run.progress.first_optimal, "episodes": run.progress.episodes, "wall_s": wall,
            "held_out": held_out(run, env), "stop": run.stop_reason}


def held_out(run, env) -> tuple[int, int, int] | None:
    """(succeeded, optimal, of) on the held-out layouts, or None without a split."""
    held = list(env.held_out_layouts)
    if not held:
        return None
    results = run.test_layouts(held)
    return sum(r.result.success for r in results), sum(r.optimal for r in results), len(held)


def sb3(scene, learn, seed: int, budget: int) -> dict:
    from sb3_anchor import sb3_first_optimal

    from uarm_tui.learn.solver import solve_layouts
    from uarm_tui.sim.factory import make_env

    env = make_env(scene)
    optima = solve_layouts(env)
    several = len(env.layouts) > 1
    out = sb3_first_optimal(env, optima, env.training_layouts, seed, budget, learn.network, learn.discount,
                            learn.epsilon, check_every=100 if several else 1)
    held = None
    if env.held_out_layouts:
        wins = opt = 0
        for k in env.held_out_layouts:
            code, total, n, t = env.layout_start_obs(k), 0.0, 0, None
            for n in range(1, scene.max_actions + 1):
                action, _ = out["model"].predict(env.observe(code), deterministic=True)
                t = env.transition(code, int(action))
                total += t.reward
                if t.terminated:
                    break
                code = t.obs
            success = bool(t is not None and t.terminated and t.success)
            wins += success
            opt += success and n == optima[k].least_actions and total >= optima[k].best_return
        held = (wins, opt, len(env.held_out_layouts))
    return {"first_optimal": out["episodes"] if out["reached"] else None, "episodes": out["episodes"],
            "wall_s": out["wall_s"], "held_out": held, "stop": "optimal" if out["reached"] else "budget"}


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


def episodes_text(k: int | None) -> str:
    return "never" if k is None else f"{k:,}"


def median_episodes(values: list[int | None]) -> str:
    finite = sorted(float("inf") if v is None else float(v) for v in values)
    m = statistics.median(finite)
    return "never" if m == float("inf") else f"{m:,.0f}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", help="scene file (default: the report's scene, with the feature view)")
    p.add_argument("--seeds", default="0-4", help="seeds, a range or a list (default 0-4)")
    p.add_argument("--split-seeds", default=None, help="held-out split seeds to try (default: the file's)")
    p.add_argument("--learners", default="dqn,linear-q,qlearning-ego,sb3-dqn")
    p.add_argument("--budget", type=int, default=10_000, help="episode budget of every learner (default 10,000)")
    p.add_argument("--step-cost", type=int, metavar="EPISODES", help="only time DQN's cost per action over this many episodes")
    add_cpu_flag(p)
    args = p.parse_args(argv)
    if args.step_cost:
        print(where(pin_to_one_core(args.cpu)))
        print(step_cost(args.step_cost, 0))
        return 0
    from uarm_tui.sweep.plan import parse_seeds

    seeds = parse_seeds(args.seeds, None, name="--seeds")
    learners = [x for x in args.learners.split(",") if x]
    unknown = set(learners) - set(LEARNERS)
    if unknown:
        p.error(f"unknown learner {sorted(unknown)[0]} (known: {', '.join(LEARNERS)})")
    splits = [None] if args.split_seeds is None else [int(s) for s in args.split_seeds.split(",")]
    print(where(pin_to_one_core(args.cpu)))
    print(f"rerun: python bench/bench_deep.py {' '.join(argv if argv is not None else sys.argv[1:])}")
    for split in splits:
        scene, learn = load(args.scene, split)
        title = args.scene or "the default scene"
        print(f"\n{title} (features){'' if split is None else f', split seed {split}'}; budget {args.budget:,} episodes")
        print(f"{'learner':<14} {'seed':>4} {'first optimal':>14} {'episodes':>9} {'wall s':>8}  held-out")
        for learner in learners:
            firsts = []
            for seed in seeds:
                if learner == "sb3-dqn":
                    try:
                        r = sb3(scene, learn, seed, args.budget)
                    except ImportError:
                        print(f"{learner:<14} not installed (pip install stable-baselines3)")
                        break
                else:
                    r = ours(scene, learn, learner, seed, args.budget)
                firsts.append(r["first_optimal"])
                h = r["held_out"]
                held = "-" if h is None else f"{h[0]}/{h[2]} succeed ({100 * h[0] / h[2]:.0f} %), {h[1]} optimal"
                print(f"{learner:<14} {seed:>4} {episodes_text(r['first_optimal']):>14} {r['episodes']:>9,} "
                      f"{r['wall_s']:>8.1f}  {held}", flush=True)
            if firsts:
                reached = sum(f is not None for f in firsts)
                print(f"{learner:<14} median {median_episodes(firsts):>9} episodes to optimal ({reached}/{len(firsts)} reached)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
