"""Simulator speed: simulated actions per second, physics on every action vs the cache.

Run:  python bench/bench_sim.py            (about half a minute)
      python bench/bench_sim.py --quick    (smaller workloads, a few seconds)

Two workloads, each timed on one core (the process is pinned to one CPU where
the OS allows it), best of ``--repeat`` runs of identical work:

(a) the uniformly random policy with a reset whenever an episode ends: the
    worst case for the physics, since most episodes end within a few actions
    in a contact, which runs the full contact-resolving simulation;
(b) a training-like mix: the exact action stream (with its resets) of a
    Q-learning run with the default settings and seed 0, replayed.

"cache off" steps every action through Pymunk, contacts found by the swept
queries; "cache off, stepped" the same with the former stepped detection
(``World(detect="stepped")``, a space stepped every substep of every move) as a
reference; "cache on, warm" replays the stream after the cache holds all of it;
"cache on, cold" starts from an empty cache, so it includes simulating every
distinct transition once (what a fresh training run sees). Figures are printed
against the floors (5,000/s cache off, 150,000/s cache on, warm), the goals of
issue 24 (cache off: 25,000/s random policy, 30,000/s training mix, both about
0.3x Taxi) and references measured in the same run: a bare Pymunk
``Space.step`` loop (one kinematic and one dynamic disc, apart) and
Gymnasium's ``Taxi`` (newest version, unwrapped) random-policy step rate.

Time is the process's CPU time (``--clock wall``: elapsed time), so other
processes on a shared machine slow a figure less; the references are timed the
same way, and the ratios to them are the figures to compare across runs.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from typing import Sequence

import gymnasium
import numpy as np
import pymunk

from bench_common import best_rate as common_best_rate, pin_to_one_core  # one pinning rule for every benchmark

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim import PickPlaceEnv
from uarm_tui.learn.run_state import RunState
from uarm_tui.sim.physics import World

FLOOR_OFF = 5_000.0
FLOOR_ON = 150_000.0
GOAL_OFF = {"(a) random policy": 25_000.0, "(b) training mix": 30_000.0}  # issue 24's moonshots, cache off
RESET = -1  # marks a reset in an action stream


CLOCK = {"cpu": time.process_time, "wall": time.perf_counter}
clock = CLOCK["cpu"]


def best_rate(work: Callable[[], int], repeat: int) -> float:
    """bench_common's best-of-N rate, on this benchmark's clock (CPU time by default)."""
    return common_best_rate(work, repeat, clock)


def uncached(detect: str = "swept") -> PickPlaceEnv:
    """The default scene with the cache off and the given contact detection."""
    env = PickPlaceEnv(cache=False)
    if detect != "swept":
        env.model.world = World(env.scene, detect=detect)
    return env


# --- references -------------------------------------------------------------------
def pymunk_steps(n: int) -> int:
    space = pymunk.Space()
    space.damping = 1e-4
    pusher = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    pusher.velocity = (100.0, 0.0)
    disc = pymunk.Body(0.05, pymunk.moment_for_circle(0.05, 0, 7.0))
    disc.position = (1e6, 0.0)  # far away: a bare step, no contact
    space.add(pusher, pymunk.Circle(pusher, 8.0), disc, pymunk.Circle(disc, 7.0))
    for _ in range(n):
        space.step(0.02)
    return n


def taxi_id() -> str:
    """The newest registered Taxi version (v3 in older Gymnasium, v4 in 1.4)."""
    ids = [k for k in gymnasium.registry if k.startswith("Taxi-v")]
    return max(ids, key=lambda k: int(k.rsplit("v", 1)[1]))


def taxi_steps(n: int, seed: int = 0) -> int:
    env = gymnasium.make(taxi_id()).unwrapped
    actions = np.random.default_rng(seed).integers(0, 6, size=n).tolist()
    env.reset(seed=seed)
    steps = 0
    for a in actions:
        _, _, terminated, _, _ = env.step(a)
        steps += 1
        if terminated or steps % 200 == 0:  # Taxi's own time limit is 200
            env.reset()
    return n


# --- action streams -------------------------------------------------------------------
def random_stream(n: int, seed: int) -> list[int]:
    """``n`` uniformly random actions, with the resets the episodes need."""
    env = PickPlaceEnv(cache=True)
    actions = np.random.default_rng(seed).integers(0, env.action_space.n, size=n).tolist()
    env.reset()
    out: list[int] = []
    for a in actions:
        out.append(a)
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
            out.append(RESET)
    return out


class _LoggingEnv(PickPlaceEnv):
    """Records every action and reset the trainer makes."""

    def __init__(self) -> None:
        super().__init__(cache=True)
        self.log: list[int] = []

    def reset(self, **kwargs):  # type: ignore[override]
        self.log.append(RESET)
        return super().reset(**kwargs)

    def step(self, action):  # type: ignore[override]
        self.log.append(int(action))
        return super().step(action)


def training_stream(seed: int, max_episodes: int | None) -> tuple[list[int], int]:
    env = _LoggingEnv()
    config = LearnConfig() if max_episodes is None else LearnConfig(max_episodes=max_episodes, min_episodes=0)
    trainer = TrainingRun(env, RunState(config, seed))
    episodes = sum(1 for _ in trainer.episodes())
    log = env.log
    first = log.index(RESET)
    return log[first:], episodes


def replay(env: PickPlaceEnv, stream: Sequence[int]) -> int:
    """Play ``stream`` on ``env``; the number of actions played."""
    step, reset = env.step, env.reset
    n = 0
    for a in stream:
        if a < 0:
            reset()
        else:
            step(a)
            n += 1
    return n


def measure(stream: list[int], repeat: int, off_actions: int) -> dict[str, float]:
    starts = [i for i, a in enumerate(stream) if a == RESET] + [len(stream)]
    cut = next((s for s in starts if sum(1 for a in stream[:s] if a >= 0) >= off_actions), len(stream))
    head = [RESET] + stream[:cut]  # whole episodes, for the physics-on-every-action run
    warm = PickPlaceEnv(cache=True)
    replay(warm, [RESET] + stream)
    n = sum(1 for a in stream if a >= 0)
    return {
        "off": best_rate(lambda: replay(uncached(), head), repeat),
        "stepped": best_rate(lambda: replay(uncached("stepped"), head), repeat),
        "cold": best_rate(lambda: replay(PickPlaceEnv(cache=True), [RESET] + stream), repeat),
        "warm": best_rate(lambda: replay(warm, [RESET] + stream), repeat),
        "actions": float(n),
        "distinct": float(warm.model.cache_size),
        "off_actions": float(sum(1 for a in head if a >= 0)),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller workloads (a few seconds)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure; the best counts (default 3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: the last allowed one)")
    parser.add_argument("--clock", choices=sorted(CLOCK), default="cpu", help="the process's CPU time (default) or wall time")
    args = parser.parse_args(argv)
    global clock
    clock = CLOCK[args.clock]
    pinned = pin_to_one_core(args.cpu)
    off_actions = 3_000 if args.quick else 10_000
    random_actions = 50_000 if args.quick else 300_000

    print(f"uarm-tui simulator benchmark  ({platform.python_implementation()} {platform.python_version()}, "
          f"pymunk {pymunk.version}, gymnasium {gymnasium.__version__}, {pinned}, {args.clock} time)")
    ref_pymunk = best_rate(lambda: pymunk_steps(100_000 if not args.quick else 20_000), args.repeat)
    ref_taxi = best_rate(lambda: taxi_steps(200_000 if not args.quick else 50_000, args.seed), args.repeat)
    print(f"reference: bare pymunk Space.step        {ref_pymunk:12,.0f} steps/s")
    print(f"reference: gymnasium {taxi_id()} (unwrapped) {ref_taxi:12,.0f} steps/s")

    t0 = time.perf_counter()
    rand = random_stream(random_actions, args.seed)
    train, episodes = training_stream(args.seed, 300 if args.quick else None)
    print(f"workloads: (a) {rand.count(RESET):,} random-policy episodes, {sum(1 for a in rand if a >= 0):,} actions "
          f"(seed {args.seed}); (b) a {episodes:,}-episode Q-learning run with the default settings "
          f"(seed {args.seed}), {sum(1 for a in train if a >= 0):,} actions [made in {time.perf_counter() - t0:.1f} s]")

    rows = [(name, measure(stream, args.repeat, off_actions)) for name, stream in
            (("(a) random policy", rand), ("(b) training mix", train))]
    print()
    print(f"{'workload':19} {'mode':19} {'actions/s':>11} {'vs floor':>9} {'vs goal':>8} {'vs stepped':>10} "
          f"{'= pymunk steps':>15} {'vs ' + taxi_id():>11}")
    for name, m in rows:
        for mode, key, floor in (("cache off", "off", FLOOR_OFF), ("cache off, stepped", "stepped", FLOOR_OFF),
                                 ("cache on, warm", "warm", FLOOR_ON), ("cache on, cold", "cold", None)):
            rate = m[key]
            vs = f"{rate / floor:8.2f}x" if floor else f"{'-':>9}"
            goal = f"{rate / GOAL_OFF[name]:7.2f}x" if key == "off" else f"{'-':>8}"
            old = f"{rate / m['stepped']:9.2f}x" if key == "off" else f"{'-':>10}"
            print(f"{name:19} {mode:19} {rate:11,.0f} {vs} {goal} {old} {ref_pymunk / rate:15.1f} {rate / ref_taxi:10.3f}x")
    print()
    print("goals (issue 24, moonshots): cache off, 25,000/s for the random policy and 30,000/s in the training mix "
          f"(about 0.3x {taxi_id()}); \"vs stepped\": the swept queries against the stepped detection, same run")
    print(f"floors: {FLOOR_OFF:,.0f}/s with physics on every action (cache off), {FLOOR_ON:,.0f}/s with the cache "
          "(warm); \"vs floor\" >= 1.00x means met")
    print("\"= pymunk steps\": one action costs as much time as this many bare pymunk steps")
    for name, m in rows:
        print(f"{name}: cache off ran its first {int(m['off_actions']):,} actions (whole episodes); the cached runs all "
              f"{int(m['actions']):,}, of which {int(m['distinct']):,} distinct transitions (cold = each simulated once)")
    ok = all(m["off"] >= FLOOR_OFF and m["warm"] >= FLOOR_ON for _, m in rows)
    print("all floors met" if ok else "SOME FLOORS NOT MET")
    return 0


if __name__ == "__main__":
    sys.exit(main())
