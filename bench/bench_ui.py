"""Training speed inside the dashboard vs headless, and key latency while training.

Run:  python bench/bench_ui.py                 (about a minute)
      python bench/bench_ui.py --repeat 2 --episodes 3000 --warm-episodes 5000   (quicker, noisier)
      python bench/bench_ui.py --agent dqn [--qstar]   (dqn on the default scene's features; about two minutes)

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

``--agent dqn`` (issue 32): the same comparison for the network learner, on the
default scene read as features (``uarm-tui --agent dqn``'s scene), seed 0,
``--episodes`` episodes (default 1,500: 5,192 actions and 4,693 gradient steps,
the network learning from episode ~250 on; a run of about five seconds), cold and
warm as above (warm with the same episode count). Its speed is quoted in actions (steps) per second,
as the issue does; the ratio is the same in episodes, both sides playing the same
episodes. Its floor is the table learners' measured ratio, 0.7.

``--qstar``: the dashboard computes Q* beside training and charts the distance
to it, as ``uarm-tui tui`` does (the default leaves it out, as the tests do): each
dashboard run starts with Q* unknown (the process's caches emptied), as a user's
first run, so Q*'s computation overlaps its training.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import sys
import dataclasses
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
DQN_FLOOR = 0.7  # issue 32: the table learners' ratio
LATENCY_FLOOR = 0.1
DQN_EPISODES = 1500


def scene_for(agent: str) -> SceneConfig:
    """The default scene, read as features for the network learner (as ``uarm-tui --agent dqn``)."""
    scene = SceneConfig()
    return dataclasses.replace(scene, observation="features") if agent == "dqn" else scene


def fixed_run(episodes: int) -> LearnConfig:
    return LearnConfig(min_episodes=episodes, max_episodes=episodes)


def headless(config: LearnConfig, model: SceneModel | None, agent: str = "qlearning") -> tuple[float, int]:
    """Episodes per second of a plain loop over the run's episodes, and its actions."""
    env = PickPlaceEnv(scene_for(agent), model=model)
    trainer = TrainingRun(env, RunState(config, 0, agent))
    t0 = time.perf_counter()
    n = steps = 0
    for r in trainer.episodes():
        n += 1
        steps += r.actions
    dt = time.perf_counter() - t0
    trainer.close()
    assert n == config.max_episodes, n
    return n / dt, steps


def forget_qstar() -> None:
    """Empty the process's Q* caches: the next dashboard computes Q* anew, as a user's first does."""
    from uarm_tui.learn import qstar
    from uarm_tui.ui.models import qstar_watch

    qstar._CACHE.clear()
    qstar_watch._WATCHES.clear()


async def _dashboard(config: LearnConfig, model: SceneModel | None, agent: str, measure_qstar: bool) -> tuple[float, int]:
    if measure_qstar:
        forget_qstar()
    app = UarmApp(DashboardContext(scene_for(agent), config, 0, agent=agent, model=model, measure_qstar=measure_qstar))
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
        for _ in range(200):  # a loaded machine: the last batch may take a while to be handled
            if screen.history.count >= config.max_episodes:
                break
            await pilot.pause(0.05)
        assert screen.history.count == config.max_episodes, (screen.history.count, config.max_episodes)
        steps = screen.history.steps
        session.close()
    return config.max_episodes / dt, steps


def dashboard(config: LearnConfig, model: SceneModel | None, agent: str = "qlearning", measure_qstar: bool = False) -> tuple[float, int]:
    return asyncio.run(_dashboard(config, model, agent, measure_qstar))


async def _latency(presses: int, seed: int, agent: str, model: SceneModel | None) -> tuple[list[float], list[float], int]:
    """Seconds from key to handler, and from key to redrawn heatmap, while training runs."""
    config = LearnConfig(min_episodes=10**7, max_episodes=10**7)
    app = UarmApp(DashboardContext(scene_for(agent), config, 0, agent=agent, model=model))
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
    ap.add_argument("--agent", choices=("qlearning", "dqn"), default="qlearning", help="the learner (default qlearning; dqn: the default scene's features)")
    ap.add_argument("--episodes", type=int, default=None, help=f"episodes per training run (default 5000; dqn {DQN_EPISODES})")
    ap.add_argument("--warm-episodes", type=int, default=None, help=f"episodes per warm training run (default 20000; dqn {DQN_EPISODES})")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each variant (default 3)")
    ap.add_argument("--presses", type=int, default=40, help="key presses for the latency test (default 40)")
    ap.add_argument("--qstar", action="store_true", help="the dashboard computes Q* beside training, as uarm-tui tui does")
    args = ap.parse_args(argv)
    agent = args.agent
    dqn = agent == "dqn"
    cold_n = args.episodes or (DQN_EPISODES if dqn else 5000)
    warm_n = args.warm_episodes or (DQN_EPISODES if dqn else 20000)
    floor = DQN_FLOOR if dqn else SPEED_FLOOR

    print(
        f"training speed: {agent}, {cold_n} episodes cold, {warm_n} warm, seed 0, "
        f"terminal {SIZE[0]}x{SIZE[1]}, {args.repeat} runs each{', Q* computed beside the dashboard' if args.qstar else ''}"
    )
    ratios = {}
    model = None
    for setting in ("cold", "warm"):
        config = fixed_run(cold_n if setting == "cold" else warm_n)
        model = None
        if setting == "warm":
            model = SceneModel(scene_for(agent))
            headless(config, model, agent)  # fill the cache
        h, d, steps = [], [], set()
        for _ in range(args.repeat):
            rate, n = headless(config, model, agent)
            h.append(rate)
            steps.add(n)
            rate, n = dashboard(config, model, agent, args.qstar)
            d.append(rate)
            steps.add(n)
        assert len(steps) == 1, f"headless and dashboard runs played different episodes: {sorted(steps)} actions"
        ratio = statistics.median(d) / statistics.median(h)
        ratios[setting] = ratio
        line = (
            f"  {setting}: headless {statistics.median(h):8,.0f} episodes/s (best {max(h):,.0f})   "
            f"dashboard {statistics.median(d):8,.0f} episodes/s (best {max(d):,.0f})   ratio {ratio:.2f}"
        )
        if dqn:
            per = steps.pop() / config.max_episodes
            line += f"\n         in actions: headless {statistics.median(h) * per:6,.0f} steps/s, dashboard {statistics.median(d) * per:6,.0f} steps/s"
        print(line)
    handled, drawn, episodes = asyncio.run(_latency(args.presses, 1, agent, model if dqn else None))
    print(f"key latency while training at full speed ({args.presses} presses of 'v', {episodes:,} episodes meanwhile):")
    print(f"  key -> handler:          {summary(handled)}")
    print(f"  key -> heatmap redrawn:  {summary(drawn)}")
    worst_ratio = min(ratios.values())
    ok_speed = worst_ratio >= floor
    ok_latency = statistics.median(drawn) <= LATENCY_FLOOR and max(handled) <= LATENCY_FLOOR
    print(f"speed ratio (worst setting) {worst_ratio:.2f} (floor {floor}): {'ok' if ok_speed else 'BELOW FLOOR'}")
    print(f"latency (median redraw {statistics.median(drawn) * 1000:.0f} ms, worst handler {max(handled) * 1000:.0f} ms; floor {LATENCY_FLOOR * 1000:.0f} ms): {'ok' if ok_latency else 'ABOVE FLOOR'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
