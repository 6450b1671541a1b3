"""The position-noise curve's reference: what an exact plan for the told position is worth.

Run:  python bench/noise_reference.py                              (scenes/anywhere.toml, 1,000 layouts, seed 1)
      python bench/noise_reference.py --layouts 200 --noise 0,2,4

For each layout ``test --layouts N --layout-seed S`` draws, and each level r (mm),
the object is told r mm off in the same direction ``test --noise`` uses
(``commands/greedy_test_noise.py``); the exact solver plans for the told layout
and its plan is played open-loop where the object really stands. A told layout
that is not valid (the told object too close to the bin) is skipped and
counted. Not a timing benchmark: it prints success rates with their 95 % Wilson
intervals, the figure a learnt policy's ``test --noise`` curve reads against
(a reference, not a bound: the solver takes any shortest plan, not the most
robust grasp point).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from uarm_tui.commands.greedy_test_noise import noise_angle, noise_levels, told_position
from uarm_tui.commands.greedy_test_stats import wilson_interval
from uarm_tui.learn.solver import solve_layouts
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.factory import load_scene, sampled_env
from uarm_tui.sim.uniform import one_layout, uniform_ranges, valid_layout

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", type=Path, default=ROOT / "scenes" / "anywhere.toml")
    p.add_argument("--layouts", type=int, default=1000)
    p.add_argument("--layout-seed", type=int, default=1)
    p.add_argument("--noise", type=noise_levels, default=(0.0, 1.0, 2.0, 3.0, 4.0, 5.0))
    args = p.parse_args()
    scene = load_scene(args.config)
    env = sampled_env(scene, args.layouts, args.layout_seed)
    box = uniform_ranges(scene)[0]
    print(f"{args.config.name}: {args.layouts:,} layouts, --layout-seed {args.layout_seed}; "
          "the solver's plan for the told layout, played where the object stands")
    for mm in args.noise:
        wins = skipped = 0
        for lay in env.layouts:
            true, bin_xy = lay["object"], lay["bin"]
            told, _ = told_position(true, mm, noise_angle(args.layout_seed, lay["index"]), box)
            if valid_layout(scene, told, bin_xy) is not None:
                skipped += 1
                continue
            plan = solve_layouts(PickPlaceEnv(model=env.model.sibling(one_layout(told, bin_xy, 0))))[0].optimum.actions
            env.reset(options={"object": true, "bin": bin_xy})
            for action in plan:
                _, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    wins += bool(info["is_success"])
                    break
        n = args.layouts - skipped
        lo, hi = wilson_interval(wins, n)
        print(f"  {mm:g} mm: {wins:,}/{n:,} succeed ({100 * wins / n:.1f}%, 95% interval {100 * lo:.1f}-{100 * hi:.1f}%)"
              + (f", {skipped} told layouts not valid (skipped)" if skipped else ""), flush=True)


if __name__ == "__main__":
    main()
