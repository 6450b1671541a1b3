"""Training speed inside the dashboard vs headless, and key latency while training.

Run:  python bench/bench_ui.py                 (about a minute)
      python bench/bench_ui.py --repeat 2 --episodes 3000 --warm-episodes 5000   (quicker, noisier)

Speed: the same training (seed 0, default settings except that the stopping
rule may not fire before ``--episodes`` (cold) or ``--warm-episodes`` (warm),
which is also the maximum, so every run trains exactly that many episodes) runs

* headless: ``TrainingRun.episodes()`` in a plain loop;
* dashboard: the training screen under ``App.run_test()`` (120x40 headless
  terminal, everything drawn as for a user), started with the space key's
  action, timed until the worker reports the end.

Each is run ``--repeat`` times, alternating, in two settings: cold (a fresh
environment per run: physics fills the transition cache, what a user sees) and
warm (the cache already full: only the learning loop is timed, the worst case
for the ratio; more episodes, so that a run lasts about a second and the
others' load on a shared machine averages out). The figure is the ratio of
medians; the floor (issue 5) is 0.5, the goal (issue 24) 0.9.

Key latency: with training running at full speed (long enough not to end),
``--presses`` key presses (the heatmap view key ``v``) are sent at random
intervals, through the terminal driver as real input (and ``pilot.press``) is;
for each we time from sending the key to (a) its handler running and (b) the
heatmap having been redrawn with the new view. The floor is 0.1 s.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import sys
import time



from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.learn.run_state import RunState
from key_latency import KeyProbe

SIZE = (120, 40)
SPEED_FLOOR = 0.5
LATENCY_FLOOR = 0.1


def fixed_run(episodes: int) -> LearnConfig:
    return LearnConfig(min_episodes=episodes, max_episodes=episodes)


def headless(config: LearnConfig, model: SceneModel | None) -> float:
    env = PickPlaceEnv(SceneConfig(), model=model)
    trainer = TrainingRun(env, RunState(config, 0))
    t0 = time.perf_counter()
    n = sum(1 for _ in trainer.episodes())
    dt = time.perf_counter() - t0
    assert n == config.max_episodes, n
    return n / dt


async def _dashboard(config: LearnConfig, model: SceneModel | None) -> float:
    app = UarmApp(DashboardContext(SceneConfig(), config, 0, model=model))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        screen = app.screen
        session = screen.session
        t0 = time.perf_counter()
        screen.action_toggle()
        while session.running or session.progress.episodes < config.max_episodes:
            await asyncio.sleep(0.002)
        dt = time.perf_counter() - t0
        await pilot.pause(0.2)
        assert screen.history.count == config.max_episodes, (screen.history.count, config.max_episodes)
        session.close()
    return config.max_episodes / dt


def dashboard(config: LearnConfig, model: SceneModel | None) -> float:
    return asyncio.run(_dashboard(config, model))


async def _latency(presses: int, seed: int) -> tuple[list[float], list[float], int]:
    """Seconds from key to handler, and from key to redrawn heatmap, while training runs."""
    config = LearnConfig(min_episodes=10**7, max_episodes=10**7)
    app = UarmApp(DashboardContext(SceneConfig(), config, 0))
    rng = random.Random(seed)
    handled: list[float] = []
    drawn: list[float] = []
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        screen = app.screen
        probe = KeyProbe(app)
        screen.action_toggle()
        await asyncio.sleep(1.0)  # let training reach full speed (past the cold start)
        for _ in range(presses):
            await asyncio.sleep(rng.uniform(0.05, 0.25))
            to_handler, to_drawn = await probe.press()
            handled.append(to_handler)
            drawn.append(to_drawn)
        episodes = screen.session.progress.episodes
        screen.session.close()
    return handled, drawn, episodes


def summary(xs: list[float]) -> str:
    xs = sorted(xs)
    p95 = xs[min(len(xs) - 1, int(round(0.95 * (len(xs) - 1))))]
    return f"median {statistics.median(xs) * 1000:6.1f} ms   p95 {p95 * 1000:6.1f} ms   max {xs[-1] * 1000:6.1f} ms"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=5000, help="episodes per training run (default 5000)")
    ap.add_argument("--warm-episodes", type=int, default=20000, help="episodes per warm training run (default 20000)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each variant (default 3)")
    ap.add_argument("--presses", type=int, default=40, help="key presses for the latency test (default 40)")
    args = ap.parse_args(argv)

    print(
        f"training speed: {args.episodes} episodes cold, {args.warm_episodes} warm, seed 0, "
        f"terminal {SIZE[0]}x{SIZE[1]}, {args.repeat} runs each"
    )
    ratios = {}
    for setting in ("cold", "warm"):
        config = fixed_run(args.episodes if setting == "cold" else args.warm_episodes)
        model = None
        if setting == "warm":
            model = SceneModel(SceneConfig())
            headless(config, model)  # fill the cache
        h, d = [], []
        for _ in range(args.repeat):
            h.append(headless(config, model))
            d.append(dashboard(config, model))
        ratio = statistics.median(d) / statistics.median(h)
        ratios[setting] = ratio
        print(
            f"  {setting}: headless {statistics.median(h):8,.0f} episodes/s (best {max(h):,.0f})   "
            f"dashboard {statistics.median(d):8,.0f} episodes/s (best {max(d):,.0f})   ratio {ratio:.2f}"
        )
    handled, drawn, episodes = asyncio.run(_latency(args.presses, 1))
    print(f"key latency while training at full speed ({args.presses} presses of 'v', {episodes:,} episodes meanwhile):")
    print(f"  key -> handler:          {summary(handled)}")
    print(f"  key -> heatmap redrawn:  {summary(drawn)}")
    worst_ratio = min(ratios.values())
    ok_speed = worst_ratio >= SPEED_FLOOR
    ok_latency = statistics.median(drawn) <= LATENCY_FLOOR and max(handled) <= LATENCY_FLOOR
    print(f"speed ratio (worst setting) {worst_ratio:.2f} (floor {SPEED_FLOOR}): {'ok' if ok_speed else 'BELOW FLOOR'}")
    print(f"latency (median redraw {statistics.median(drawn) * 1000:.0f} ms, worst handler {max(handled) * 1000:.0f} ms; floor {LATENCY_FLOOR * 1000:.0f} ms): {'ok' if ok_latency else 'ABOVE FLOOR'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
