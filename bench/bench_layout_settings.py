"""Learning settings for random layouts: episodes to the generalised stopping rule.

The report's scene with the object at random (a handful of layouts), seeds 0-2,
for a few (epsilon, decay, learn rate) settings, the report's defaults first as
the reference. Prints episodes to the rule (or "never" within the cap) and wall
time per run (one shared transition cache, so later runs are faster).

    python bench/bench_layout_settings.py
"""

from __future__ import annotations

import time

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.factory import scene_from_mapping
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState

SETTINGS = [(0.3, 1e-5, 0.5), (0.3, 3e-5, 0.5), (0.5, 2e-5, 0.5), (0.3, 1e-5, 1.0)]
CAP = 40_000


def main() -> None:
    env = PickPlaceEnv(scene_from_mapping({"layout": {"object": "random"}}))
    print(f"{len(env.layouts)} layouts; cap {CAP:,} episodes; min_episodes 0")
    print(f"{'epsilon':>7} {'decay':>7} {'rate':>5} {'seed':>4} {'episodes':>9} {'wall s':>7}")
    for eps, decay, rate in SETTINGS:
        for seed in range(3):
            t0 = time.perf_counter()
            t = TrainingRun(env, RunState(LearnConfig(epsilon=eps, epsilon_decay=decay, learn_rate=rate, max_episodes=CAP, min_episodes=0), seed))
            for _ in t.episodes():
                pass
            done = f"{t.progress.episodes:,}" if t.stopped_by_rule else "never"
            print(f"{eps:>7g} {decay:>7g} {rate:>5g} {seed:>4} {done:>9} {time.perf_counter() - t0:>7.2f}", flush=True)


if __name__ == "__main__":
    main()
