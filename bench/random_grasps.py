"""How often a random policy grasps on a continuous scene: why exploring starts there cover every height.

Run:  python bench/random_grasps.py                        (scenes/anywhere.toml, 1,500 episodes a row, seed 0)
      python bench/random_grasps.py --episodes 5000 --seed 3

Two rows, each the same number of drawn episodes of uniformly random actions
(up to the scene's max_actions): starting at the start height (every lattice xy
of it, as the lattice scenes' exploring starts), and at every start position
the env offers (``env.start_positions``: every height above the object on a
continuous scene). It prints the share of episodes with a first grasp, with
its 95 % Wilson interval, and how they ended. Not a timing benchmark.
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np

from uarm_tui.commands.greedy_test_stats import wilson_interval
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.factory import load_scene

ROOT = Path(__file__).resolve().parents[1]
FIRST_GRASP = 6  # the report's rule number (sim/interface.py RULES)


def random_episodes(env: PickPlaceEnv, starts: list, episodes: int, seed: int) -> tuple[int, collections.Counter]:
    """(episodes with a first grasp, how they ended) over ``episodes`` drawn episodes."""
    rng = np.random.default_rng(seed)
    grasps, ends = 0, collections.Counter()
    for k in range(episodes):
        _, info = env.reset(seed=seed * 1_000_003 + k, options={"gripper": starts[int(rng.integers(len(starts)))]})
        grasped = False
        while True:
            _, _, done, truncated, info = env.step(int(rng.integers(env.action_space.n)))
            grasped |= info["rule"] == FIRST_GRASP
            if done or truncated:
                break
        grasps += grasped
        ends[info["rule_name"]] += 1
    return grasps, ends


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", type=Path, default=ROOT / "scenes" / "anywhere.toml")
    p.add_argument("--episodes", type=int, default=1500)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    env = PickPlaceEnv(load_scene(args.config))
    top = max(p[2] for p in env.start_positions)
    rows = {"start height only": [p for p in env.start_positions if p[2] == top], "every start position": list(env.start_positions)}
    print(f"{args.config.name}: {args.episodes:,} random-action episodes a row, seed {args.seed}")
    for name, starts in rows.items():
        grasps, ends = random_episodes(env, starts, args.episodes, args.seed)
        lo, hi = wilson_interval(grasps, args.episodes)
        ended = ", ".join(f"{k} {v:,}" for k, v in ends.most_common())
        print(f"  {name:<22} ({len(starts):>3} starts): {grasps:,} grasped ({100 * grasps / args.episodes:.2f} %, "
              f"95 % interval {100 * lo:.2f}-{100 * hi:.2f} %); ended: {ended}")


if __name__ == "__main__":
    main()
