"""Training speed: the default run to the stopping rule, a Gymnasium Q-learning loop
against Taxi, and how fast ``uarm-tui --help`` answers.

Run:  python bench/bench_train.py            (about two minutes)
      python bench/bench_train.py --quick    (one run of each, smaller Gymnasium workload)

(a) Default training, seeds 0-4, each in a fresh process pinned to one core (so
    the transition cache starts empty, as for a user), timed after the imports
    (interpreter start excluded):
      core    - PickPlaceEnv + TrainingRun + exact optimum (solve) + episodes to the stopping rule;
      command - the whole ``uarm-tui train --seed N`` in-process (main([...])): the core plus
                CSV, log, replays and the table file, the summary and the greedy test.
    Best of ``--repeat`` processes. Also printed: episodes and steps needed,
    the first success and the first episode whose greedy policy is optimal.
    Floor: under 1 s for the default run (seed 0); every seed is shown.
(b) One tabular Q-learning loop (epsilon-greedy 0.1, learn rate 0.5, discount
    0.8, lists of floats, ``gymnasium.make`` with its default wrappers) over
    ``uarm_tui/PickPlace-v0`` and over Gymnasium's newest Taxi, in one process on
    one core. Steps/s for the first ``--cold`` steps (our transition cache
    filling: real Pymunk physics for every new state-action pair) and, after
    that, the best of ``--repeat`` interleaved runs of ``--chunk`` steps (steady
    state), and the ratio ours / Taxi.
    Floor: ours >= 2x Taxi (steady state; the cold figure is printed beside it).
(c) ``uarm-tui --help`` wall time by subprocess, median of ``--repeat`` runs,
    against ``python -c pass`` measured the same way. Floor: under 0.3 s.
(d) The main command as a user waits for it: ``uarm-tui train --seed 0`` as a
    whole process (interpreter start and imports included), beside a script
    with the same Q-learning settings on Gymnasium's newest Taxi (epsilon 0.3
    decaying by 3e-5 per episode, learn rate 0.5, discount 0.8, at most 100
    actions per episode, as many episodes as our run takes, one CSV row per
    episode and the table saved with NumPy), each the median of ``--repeat``
    processes, wall time and the children's CPU time. Goal (issue 24): at most
    1.0x the Taxi script.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_common import pin_to_one_core  # one pinning rule for every benchmark

FLOOR_TRAIN_S = 1.0
FLOOR_RATIO = 2.0
FLOOR_HELP_S = 0.3
SEEDS = range(5)


# --- (a) child processes ------------------------------------------------------------
def child_core(seed: int) -> dict:
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.sim.env import PickPlaceEnv

    t0 = time.perf_counter()
    trainer = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), seed))
    least = trainer.optimum.least_actions
    t1 = time.perf_counter()
    for _ in trainer.episodes():
        pass
    t2 = time.perf_counter()
    p = trainer.progress
    return {
        "seed": seed, "solve_s": t1 - t0, "core_s": t2 - t0, "episodes": p.episodes, "steps": p.steps,
        "first_success": p.first_success, "first_optimal": p.first_optimal, "stop": trainer.stop_reason,
        "least_actions": least, "states": len(trainer.values),
    }


def child_command(seed: int) -> dict:
    import contextlib
    import io

    from uarm_tui.cli import main
    from uarm_tui.learn import run, storage  # noqa: F401  (imports are not what we time)
    from uarm_tui.replay import recorder  # noqa: F401

    with tempfile.TemporaryDirectory() as d:
        out = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(out):
            rc = main(["train", "--seed", str(seed), "--out-dir", f"{d}/t", "--replays-dir", f"{d}/r", "--json"])
        wall = time.perf_counter() - t0
    res = json.loads(out.getvalue())
    return {"rc": rc, "command_s": wall, "test": res["test"], "table_bytes": res["table_bytes"]}


def in_child(mode: str, seed: int, repeat: int) -> dict:
    """The fastest of ``repeat`` fresh processes (identical work: same seed, same result)."""
    best: dict | None = None
    key = f"{mode}_s"
    for _ in range(repeat):
        p = subprocess.run(
            [sys.executable, __file__, f"--child-{mode}", str(seed)], capture_output=True, text=True, check=True
        )
        res = json.loads(p.stdout.strip().splitlines()[-1])
        if best is None or res[key] < best[key]:
            best = res
    assert best is not None
    return best


def bench_training(repeat: int) -> bool:
    print(f"(a) default training to the stopping rule (fresh process per run, imports excluded, best of {repeat})")
    print("  seed  episodes   steps  first success  first optimal  states  solve s  core s  command s  test")
    ok = True
    worst = 0.0
    for seed in SEEDS:
        core = in_child("core", seed, repeat)
        cmd = in_child("command", seed, repeat)
        t = cmd["test"]
        test = f"{'success' if t['success'] else 'FAIL'} {t['steps']} actions {t['reward']:+g}"
        print(
            f"  {seed:>4}  {core['episodes']:>8}  {core['steps']:>6}  {core['first_success']!s:>13}  "
            f"{core['first_optimal']!s:>13}  {core['states']:>6}  {core['solve_s']:>7.3f}  {core['core_s']:>6.3f}  "
            f"{cmd['command_s']:>9.3f}  {test}"
        )
        ok &= core["stop"] == "stopping_rule"
        worst = max(worst, cmd["command_s"])
        if seed == 0:
            default_s = cmd["command_s"]
            size = cmd["table_bytes"]
    verdict = "PASS" if default_s < FLOOR_TRAIN_S else "MISS"
    print(f"  default run (seed 0): {default_s:.3f} s for the whole command; floor < {FLOOR_TRAIN_S} s: {verdict}")
    print(f"  slowest seed: {worst:.3f} s ({'within' if worst < FLOOR_TRAIN_S else 'over'} the floor)")
    print(f"  table file of the default run: {size} bytes ({size / 1e6:.3f} MB; limit 1 MB)")
    return ok and default_s < FLOOR_TRAIN_S


# --- (b) the Gymnasium loop ---------------------------------------------------------------
def q_loop(env, q: list[list[float]], rng: random.Random, steps: int, epsilon: float = 0.1) -> float:
    """Tabular Q-learning through the Gymnasium API; returns steps per second."""
    n_actions = int(env.action_space.n)
    obs, _ = env.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        row = q[obs]
        action = rng.randrange(n_actions) if rng.random() < epsilon else row.index(max(row))
        nxt, reward, terminated, truncated, _ = env.step(action)
        target = reward if terminated else reward + 0.8 * max(q[nxt])
        row[action] += 0.5 * (target - row[action])
        obs = nxt
        if terminated or truncated:
            obs, _ = env.reset()
    return steps / (time.perf_counter() - t0)


def newest_taxi() -> str:
    import gymnasium

    taxis = sorted((k for k in gymnasium.registry if k.startswith("Taxi-v")), key=lambda k: int(k.split("-v")[1]))
    return taxis[-1]


def bench_gymnasium(cold: int, chunk: int, repeat: int) -> bool:
    import warnings

    import gymnasium

    import uarm_tui

    warnings.filterwarnings("ignore")
    taxi = newest_taxi()
    print(f"\n(b) tabular Q-learning through gymnasium.make: the first {cold:,} steps, then best of {repeat} x {chunk:,} steps")
    runs = {}
    for env_id in (uarm_tui.ENV_ID, taxi):
        env = gymnasium.make(env_id)
        env.reset(seed=0)
        q = [[0.0] * int(env.action_space.n) for _ in range(int(env.observation_space.n))]
        runs[env_id] = [env, q, random.Random(0), q_loop(env, q, random.Random(0), cold), 0.0]
    model = getattr(runs[uarm_tui.ENV_ID][0].unwrapped, "model", None)
    simulated_cold = getattr(model, "simulated", None)
    for _ in range(repeat):  # interleaved, so both see the same machine load
        for run in runs.values():
            run[4] = max(run[4], q_loop(run[0], run[1], run[2], chunk))
    for env_id, (env, _, _, first, steady) in runs.items():
        extra = ""
        if env_id == uarm_tui.ENV_ID and simulated_cold is not None:
            extra = f"  (Pymunk-simulated transitions: {simulated_cold} in the first phase, {model.simulated - simulated_cold} after)"
        print(f"  {env_id:<24} first {cold:,}: {first:>9,.0f} steps/s   then: {steady:>9,.0f} steps/s{extra}")
        env.close()
    ours, theirs = runs[uarm_tui.ENV_ID], runs[taxi]
    cold_ratio, ratio = ours[3] / theirs[3], ours[4] / theirs[4]
    print(f"  ratio ours / {taxi}: {ratio:.2f}x steady state, {cold_ratio:.2f}x while our cache fills")
    print(f"  floor >= {FLOOR_RATIO}x (steady state): {'PASS' if ratio >= FLOOR_RATIO else 'MISS'}")
    return ratio >= FLOOR_RATIO


# --- (d) the whole main command -----------------------------------------------------------
TAXI_SCRIPT = """
import csv, random, sys, numpy as np, gymnasium
episodes, out = int(sys.argv[1]), sys.argv[2]
taxi = max((k for k in gymnasium.registry if k.startswith("Taxi-v")), key=lambda k: int(k.split("-v")[1]))
env = gymnasium.make(taxi).unwrapped
n_s, n_a = env.observation_space.n, env.action_space.n
q = [[0.0] * n_a for _ in range(n_s)]
rng = random.Random(0)
eps, rows = 0.3, []
for ep in range(episodes):
    s, _ = env.reset(seed=ep)
    total, steps = 0.0, 0
    for steps in range(1, 101):
        a = rng.randrange(n_a) if rng.random() < eps else max(range(n_a), key=q[s].__getitem__)
        s2, r, term, trunc, _ = env.step(a)
        q[s][a] += 0.5 * (r + (0.0 if term else 0.8 * max(q[s2])) - q[s][a])
        s, total = s2, total + r
        if term:
            break
    rows.append((ep, int(term), total, steps, f"{eps:.6f}"))
    eps = max(0.0, eps - 3e-5)
with open(out + ".csv", "w", newline="") as f:
    csv.writer(f).writerows(rows)
np.savez(out + ".npz", q=np.array(q))
"""


def median_process(cmd: list[str], repeat: int) -> tuple[float, float]:
    """Median wall time and median CPU time (user + system) of ``repeat`` runs of ``cmd``."""
    import resource

    walls, cpus = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def bench_command(repeat: int, episodes: int = 2502) -> bool:
    script = shutil.which("uarm-tui") or str(Path(sys.executable).with_name("uarm-tui"))
    print(f"\n(d) the whole main command, median of {repeat} processes (wall / CPU time)")
    with tempfile.TemporaryDirectory() as d:
        ours = median_process([script, "train", "--seed", "0", "--out-dir", f"{d}/t", "--replays-dir", f"{d}/r",
                               "--quiet", "--force"], repeat)
        taxi = median_process([sys.executable, "-c", TAXI_SCRIPT, str(episodes), f"{d}/taxi"], repeat)
        with open(f"{d}/taxi.csv") as f:
            taxi_steps = sum(int(row.split(",")[3]) for row in f)
    print(f"  uarm-tui train --seed 0 (2,502 episodes, 10,246 steps, the greedy checks, the solver, all files)"
          f"  {ours[0]:.3f} s / {ours[1]:.3f} s")
    print(f"  Taxi script, same Q-learning settings ({episodes:,} episodes, {taxi_steps:,} steps)"
          f"  {taxi[0]:.3f} s / {taxi[1]:.3f} s (reference)")
    ratio = ours[1] / taxi[1]
    print(f"  ours / Taxi: {ours[0] / taxi[0]:.2f}x wall, {ratio:.2f}x CPU; goal <= 1.0x: {'MET' if ratio <= 1.0 else 'NOT MET'}")
    return True


# --- (c) --help ----------------------------------------------------------------------------
def median_wall(cmd: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_help(repeat: int) -> bool:
    script = shutil.which("uarm-tui") or str(Path(sys.executable).with_name("uarm-tui"))
    print(f"\n(c) start-up, median of {repeat} subprocess runs")
    median_wall([sys.executable, "-c", "pass"], 2)  # warm the OS file cache
    base = median_wall([sys.executable, "-c", "pass"], repeat)
    helps = {"uarm-tui --help": median_wall([script, "--help"], repeat)}
    helps["python -m uarm_tui --help"] = median_wall([sys.executable, "-m", "uarm_tui", "--help"], repeat)
    print(f"  python -c pass                 {base:.3f} s (reference)")
    for name, t in helps.items():
        print(f"  {name:<30} {t:.3f} s ({t / base:.1f}x the bare interpreter)")
    worst = max(helps.values())
    print(f"  floor < {FLOOR_HELP_S} s: {'PASS' if worst < FLOOR_HELP_S else 'MISS'}")
    return worst < FLOOR_HELP_S


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one run of each, smaller Gymnasium workload")
    ap.add_argument("--cold", type=int, default=None, help="first-phase steps of (b) (default 200,000)")
    ap.add_argument("--chunk", type=int, default=None, help="steps per steady-state run of (b) (default 200,000)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each training and steady-state measurement")
    ap.add_argument("--help-repeat", type=int, default=11, help="runs of each start-up measurement")
    ap.add_argument("--only-command", action="store_true", help="only (d), the whole main command beside the Taxi script")
    ap.add_argument("--child-core", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--child-command", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    pin_to_one_core()
    if args.child_core is not None:
        print(json.dumps(child_core(args.child_core)))
        return 0
    if args.child_command is not None:
        print(json.dumps(child_command(args.child_command)))
        return 0
    cold = args.cold or (50_000 if args.quick else 200_000)
    chunk = args.chunk or (50_000 if args.quick else 200_000)
    repeat = 1 if args.quick else args.repeat
    import platform

    print(f"uarm-tui training benchmark: Python {platform.python_version()}, {platform.machine()}, {pin_to_one_core()}\n")
    if args.only_command:
        bench_command(args.repeat)
        return 0
    results = [bench_training(repeat), bench_gymnasium(cold, chunk, repeat), bench_help(args.help_repeat)]
    bench_command(repeat if args.quick else max(args.repeat, 5))
    print("\nall floors met" if all(results) else "\nsome floors missed (see MISS above)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
