"""Large spaces: a fine lattice with relative moves, and transfer to held-out
layouts with the egocentric view, each beside its baselines, in the same run.

Run:  python bench/bench_large.py                  (seeds 0 to 2)
      python bench/bench_large.py --quick          (seed 0 only)
      python bench/bench_large.py --part fine      (or --part transfer)
      python bench/bench_large.py --part transfer --no-baselines --seeds 0 1 2 3 4 5 6 7 8 9

Part "fine" (``scenes/fine.toml``: step 0.01, relative moves): training with the
scene's learning settings until the stopping rule, on one core: episodes, wall
time, visited states, the table's saved size, the first episode after which the
greedy policy was the solver's optimum ("first opt"), and whether it still is at
the end ("train opt"); beside the report's lattice actions on the same lattice
(717 actions) given ``--baseline-episodes`` episodes.

Part "transfer" (``scenes/wide-transfer.toml``: the wide scene's 60 layouts with
relative moves, the egocentric view and an 80/20 held-out split): training on
the training layouts only, then the greedy policy on the 12 held-out layouts
(success and optimal rates), beside the same run with the absolute view and
with the report's lattice actions (absolute view), each given as many episodes.
Goals (issue 12): fine scene
learned in under 60 s; at least 90 % success on held-out layouts.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bench_layouts import run  # noqa: E402
from bench_common import add_cpu_flag, median_interval, pin_to_one_core, where  # noqa: E402

from uarm_tui.learn.config import load_learn  # noqa: E402
from uarm_tui.sim.factory import load_scene  # noqa: E402

FINE = ROOT / "scenes" / "fine.toml"
TRANSFER = ROOT / "scenes" / "wide-transfer.toml"
HEADER = (
    f"{'variant':>24} {'seed':>4} {'episodes':>9} {'first opt':>9} {'stop':>14} {'wall s':>7} {'states':>8} {'table KB':>9} "
    f"{'pymunk':>7} {'train opt':>9} {'held-out ok':>11} {'held-out opt':>12}"
)


def table_memory(trainer) -> str:
    """The sparse table's memory (its dict, row lists and floats), beside the size
    of the observation space it would take densely."""
    table = trainer.values
    n = sys.getsizeof(table.rows) + sum(sys.getsizeof(r) + sum(sys.getsizeof(v) for v in r) for r in table.rows.values())
    dense = table.n_states * table.n_actions * 8
    return (
        f"memory: {len(table):,} visited states take {n / 1e6:.1f} MB in memory ({n / max(len(table), 1):.0f} B each); "
        f"a dense float64 table of all {table.n_states:,} observations would take {dense / 1e6:,.0f} MB"
    )


def held_out(trainer) -> tuple[int, int, int]:
    """(successes, optimal, layouts) of the greedy policy on the held-out layouts."""
    tested = trainer.test_layouts(list(trainer.env.held_out_layouts))
    return sum(t.result.success for t in tested), sum(t.optimal for t in tested), len(tested)


def line(name: str, seed: int, r: dict, held: tuple[int, int, int] | None) -> str:
    trainer = r["trainer"]
    n_train = len(trainer.training_layouts)
    trained = sum(trainer.test_layouts([k])[0].optimal for k in trainer.training_layouts) if held else r["optimal"]
    tail = f"{held[0]:>5}/{held[2]:<5} {held[1]:>6}/{held[2]:<5}" if held else f"{'-':>11} {'-':>12}"
    first = trainer.progress.first_optimal
    return (
        f"{name:>24} {seed:>4} {r['episodes']:>9,} {'-' if first is None else f'{first:,}':>9} {r['stop']:>14} {r['wall']:>7.2f} {r['states']:>8,} "
        f"{r['bytes'] / 1000:>9,.1f} {r['physics']:>7.1%} {trained:>4}/{n_train:<4} {tail}"
    )


def fine(seeds: list[int], baseline_episodes: int) -> None:
    scene, learn = load_scene(FINE), load_learn(FINE)
    lattice = dataclasses.replace(scene, actions="lattice")
    print(f"fine: {FINE.name}, {scene.counts()} lattice points; relative moves (8 actions) beside lattice moves")
    print(HEADER)
    for seed in seeds:
        r = run(scene, learn, seed)
        print(line("relative (fine.toml)", seed, r, None), flush=True)
    print(table_memory(r["trainer"]))
    for seed in seeds:
        capped = dataclasses.replace(learn, max_episodes=baseline_episodes, min_episodes=0)
        r = run(lattice, capped, seed)
        print(line("lattice actions", seed, r, None) + f"  successes: {r['trainer'].progress.successes:,}", flush=True)


def transfer(seeds: list[int], baselines_too: bool = True) -> None:
    scene, learn = load_scene(TRANSFER), load_learn(TRANSFER)
    absolute = dataclasses.replace(scene, observation="absolute", bin_sight=0)
    baselines = {
        "relative, absolute": absolute,
        "lattice, absolute": dataclasses.replace(absolute, actions="lattice"),
    }
    print(f"transfer: {TRANSFER.name}, held-out share {scene.layout.held_out:g} (split seed {scene.layout.split_seed}); "
          "each baseline gets the episodes the egocentric run of its seed used")
    print(HEADER)
    firsts, episodes, walls, succeeded = [], [], [], []
    for seed in seeds:
        r = run(scene, learn, seed)
        held = held_out(r["trainer"])
        print(line("relative, egocentric", seed, r, held), flush=True)
        print(table_memory(r["trainer"]))
        firsts.append(r["trainer"].progress.first_optimal)
        episodes.append(r["episodes"])
        walls.append(r["wall"])
        succeeded.append(held[0])
        budget = dataclasses.replace(learn, max_episodes=r["episodes"])
        for name, variant in baselines.items() if baselines_too else ():
            b = run(variant, budget, seed)
            print(line(name, seed, b, held_out(b["trainer"])), flush=True)
    print("relative, egocentric; medians over the seeds, 95 % bootstrap intervals:")
    print(f"  held-out layouts the greedy policy succeeds on: {median_interval(succeeded)}")
    print(f"  episodes run: {median_interval(episodes)}")
    print(f"  episodes to the first optimal greedy policy on every training layout: {median_interval(firsts)}")
    print(f"  wall time, s: {median_interval(walls, 1)}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="seed 0 only")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--part", choices=("fine", "transfer", "both"), default="both")
    p.add_argument("--no-baselines", action="store_true", help="transfer: the egocentric runs only")
    p.add_argument("--baseline-episodes", type=int, default=10_000, help="episodes given to lattice actions on the fine lattice")
    add_cpu_flag(p)
    args = p.parse_args(argv)
    print(where(pin_to_one_core(args.cpu)))
    seeds = [0] if args.quick else args.seeds
    if args.part in ("fine", "both"):
        fine(seeds, args.baseline_episodes)
    if args.part in ("transfer", "both"):
        transfer(seeds, not args.no_baselines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
