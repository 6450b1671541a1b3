"""Parallel actors feeding one learner, against the serial run, measured in the same run.

Run:  python bench/bench_actors.py                       (wide scene and DQN, seed 0, 3 repeats)
      python bench/bench_actors.py --part wide --repeat 5
      python bench/bench_actors.py --part dqn --seeds 0 1
      python bench/bench_actors.py --part wide --publish-every 1 8 32   (staleness vs hand-outs)

Every figure is a whole training run to its stop (the generalised stopping rule on
``scenes/wide.toml`` with Q-learning and the file's ``[learn]``; the report's
stopping rule for ``dqn`` on the default scene with the feature view), the
variants of one repetition run one after another, and each repetition's ratio
is against the serial run of that same repetition (the machine's speed drifts).
Nothing is pinned: the actors need both cores.

Variants: ``serial`` (one process), ``rounds`` (``--actors 2``, byte-identical
runs), ``rounds-overlap`` (round r + 1 handed out before round r is applied, so
the actors never wait for the learner; only with ``--overlap``), ``async``
(``--actors 2 --async``), ``hogwild`` (``--actors 2 --hogwild``: actor-learners on one
shared table, no central learner), ``hogwild-a3c`` (the same, each actor-learner's
epsilon ending at its own floor, as Mnih et al. 2016), ``hogwild-own-cache`` (each actor-learner
simulating all it needs itself, not reading the others' from the shared transition table; with ``--unshared``),
``hogwild-shared-adam`` (dqn: one Adam state for all
actor-learners instead of one each), ``hogwild-1`` (one process on
the shared table: what the shared table itself costs), ``rounds-unshared`` (the actors keep what they
simulate to themselves: what sharing saves; only with ``--unshared``), ``rounds-pickled`` (they hand
each other what they simulate as pickles through the learner, as on Ray, not through the shared table;
only with ``--unshared``) and
``rounds-ape-x`` (actor i explores at epsilon^(1 + 7i/(N-1)); with
``--apex``), ``serial-pair`` (two independent serial runs of the seed side by side,
one per process, sharing nothing: what two busy processes cost each other on this
machine, the floor under any two-process design's CPU per episode) and ``ray`` (``--actors 2 --ray``: a new local Ray; skipped without the ``[ray]``
extra; its start-up is counted).

Per run it prints wall time, episodes to the stop (staleness may cost episodes),
the learner's share of the wall time (its own work: applying updates, the
greedy checks; the rest it waits for actors; Amdahl bounds the speed-up by it),
the transitions simulated with physics and how many of them twice, and at the
end, from the measured per-episode costs, the speed-up to expect from N actors
on a machine with enough cores (docs/training.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bench_common import where  # noqa: E402

from uarm_tui.errors import UarmError  # noqa: E402
from uarm_tui.learn.agents import hogwild_learners  # noqa: E402
from uarm_tui.learn.config import LearnConfig, load_learn  # noqa: E402
from uarm_tui.learn.run import TrainingRun  # noqa: E402
from uarm_tui.learn.run_state import RunState  # noqa: E402
from uarm_tui.sim.factory import load_scene, make_env  # noqa: E402

WIDE = ROOT / "scenes" / "wide.toml"
DEEP = ROOT / "scenes" / "deep.toml"


@dataclasses.dataclass(frozen=True)
class Measured:
    variant: str
    seed: int
    wall: float
    episodes: int
    first_optimal: int | None
    stop: str
    learner_cpu: float  # the calling process's CPU seconds (the learner, or the whole serial run)
    learner_share: float | None  # with actors: the learner's own share of the wall time
    physics: int  # transitions simulated with physics (all processes)
    duplicated: int
    actor_busy: float
    actor_cpu: float
    checksum: str
    parent_share: float = 0.0  # hogwild: the share of the episodes this process played itself


def train(scene: Any, learn: LearnConfig, agent: str, seed: int, variant: str) -> Measured:
    env = make_env(scene)
    run = TrainingRun(env, RunState(learn, seed, agent))
    if variant == "ray":
        from uarm_tui.learn.actors.ray_actors import ray_pool

        run.host_actors(ray_pool("local"))
    if variant == "rounds-overlap" and run.actors is not None:
        run.actors.overlap = True
    if (variant.endswith("-unshared") or variant == "hogwild-own-cache") and run.actors is not None:
        run.actors.share_simulated = False
    if variant == "rounds-pickled" and run.actors is not None:
        run.actors.share_in_place = False
    if variant == "hogwild-shared-adam" and run.actors is not None:
        run.actors.shared_adam = True
    run.optimum  # noqa: B018  (solved before the clock starts, as train does before training)
    physics_before = env.simulated_count
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        for _ in run.episodes():
            pass
    finally:
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        run.close()
    stats = run.actor_stats
    report = None if stats is None else stats.report(wall)
    own = getattr(run.actors, "own_cpu", None)  # hogwild: this process played too
    children_cpu = 0.0 if stats is None else stats.cpu_seconds - (own or 0.0)
    from uarm_tui.learn.storage import table_checksum

    return Measured(
        variant, seed, wall, run.progress.episodes, run.progress.first_optimal, str(run.stop_reason), cpu,
        None if report is None else report.get("learner_share"),
        (env.simulated_count - physics_before) + (0 if stats is None else stats.physics),
        0 if stats is None else stats.duplicated, 0.0 if stats is None else stats.busy_seconds,
        children_cpu, table_checksum(run.values)[:12],
        (stats.per_actor[0] / max(1, sum(stats.per_actor))) if own is not None else 0.0,
    )


def pair(scene: Any, learn: LearnConfig, agent: str, seed: int) -> Measured:
    """Two serial runs of ``seed`` at once, each in a fresh process of its own: the
    same work twice, sharing nothing (the two start about a second apart, as the
    pool spawns them; each clocks its own training only). Wall time is the later one's; the CPU per
    episode (``learner_cpu`` / ``episodes``) is the two processes' mean, so it reads
    against one serial run's as the price of two busy processes on the machine."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        a, b = [f.result() for f in [pool.submit(train, scene, learn, agent, seed, "serial") for _ in range(2)]]
    if a.checksum != b.checksum:
        raise UarmError(f"two serial runs of seed {seed} gave different tables ({a.checksum}, {b.checksum})")
    return dataclasses.replace(a, variant="serial-pair", wall=max(a.wall, b.wall), learner_cpu=(a.learner_cpu + b.learner_cpu) / 2)


def variants_of(args: argparse.Namespace) -> list[tuple[str, dict[str, Any]]]:
    out: list[tuple[str, dict[str, Any]]] = [("serial", {"actors": 1})]
    for k in args.publish_every:
        tag = "" if len(args.publish_every) == 1 else f" K={k}"
        out.append(("rounds" + tag, {"actors": args.actors, "publish_every": k}))
        if args.overlap:
            out.append(("rounds-overlap" + tag, {"actors": args.actors, "publish_every": k}))
        if args.apex:
            out.append(("rounds-ape-x" + tag, {"actors": args.actors, "publish_every": k, "actor_epsilon": "ape-x"}))
        if args.unshared:
            out.append(("rounds-unshared" + tag, {"actors": args.actors, "publish_every": k}))
            out.append(("rounds-pickled" + tag, {"actors": args.actors, "publish_every": k}))
        out.append(("async" + tag, {"actors": args.actors, "publish_every": k, "actor_mode": "async"}))
    out.append(("hogwild", {"actors": args.actors, "actor_mode": "hogwild"}))
    out.append(("hogwild-a3c", {"actors": args.actors, "actor_mode": "hogwild", "actor_epsilon": "a3c"}))
    if args.unshared:  # hogwild reads the others' transitions from a shared table: this measures without
        out.append(("hogwild-own-cache", {"actors": args.actors, "actor_mode": "hogwild"}))
    out.append(("hogwild-shared-adam", {"actors": args.actors, "actor_mode": "hogwild"}))  # dqn only
    out.append(("hogwild-1", {"actors": 1, "actor_mode": "hogwild"}))
    out.append(("serial-pair", {"actors": 1}))
    if args.only:
        out = [v for v in out if v[0] == "serial" or v[0].split(" ")[0] in args.only]
    if not args.no_ray:
        try:
            import ray  # noqa: F401

            from uarm_tui.learn.actors.ray_actors import ray_pool  # noqa: F401

            out.append(("ray", {"actors": args.actors, "publish_every": args.publish_every[0]}))
        except ImportError as exc:
            print(f"ray: skipped ({exc})")
    return out


def part(name: str, scene: Any, learn: LearnConfig, agent: str, args: argparse.Namespace) -> list[Measured]:
    print(f"\n## {name}: {agent}, {args.repeat} repeats, seeds {args.seeds}")
    print(f"{'variant':<22} {'seed':>4} {'wall s':>7} {'vs serial':>9} {'episodes':>8} {'first opt':>9} {'stop':<14} "
          f"{'learner':>7} {'cpu/ep ms':>9} {'physics':>8} {'twice':>6} {'table':<12}")
    rows: list[Measured] = []
    for seed in args.seeds:
        for _ in range(args.repeat):
            serial: Measured | None = None
            for variant, overrides in variants_of(args):
                base = variant.split(" ")[0]
                if base.startswith("hogwild") and agent not in hogwild_learners():
                    continue  # a learner actor-learners cannot share (docs/training.md)
                if base == "hogwild-shared-adam" and agent != "dqn":
                    continue  # a table has no optimiser
                try:
                    settings = dataclasses.replace(learn, **overrides)
                    m = pair(scene, settings, agent, seed) if base == "serial-pair" else train(scene, settings, agent, seed, base)
                except UarmError as exc:  # e.g. rounds with a guide table (scenes/deep.toml)
                    print(f"{variant:<22} {seed:>4} refused: {exc}", flush=True)
                    continue
                m = dataclasses.replace(m, variant=variant)
                serial = m if variant == "serial" else serial
                ratio = m.wall / serial.wall if serial else float("nan")
                share = "-" if m.learner_share is None else f"{m.learner_share:.0%}"
                cpu = (m.learner_cpu + m.actor_cpu) / m.episodes * 1e3  # every process's CPU per episode
                print(f"{m.variant:<22} {seed:>4} {m.wall:>7.1f} {ratio:>8.2f}x {m.episodes:>8,} "
                      f"{m.first_optimal if m.first_optimal is not None else '-':>9} {m.stop:<14} {share:>7} "
                      f"{cpu:>9.3f} {m.physics:>8,} {m.duplicated:>6,} {m.checksum:<12}", flush=True)
                rows.append(m)
    summarise(rows)
    return rows


def hogwild_model(rows: list[Measured], serial_rows: list[Measured]) -> None:
    """Actor-learners: CPU per episode against serial, and the speed-up the measured costs imply."""
    for variant in sorted({r.variant for r in rows if r.variant.startswith("hogwild") and r.variant != "hogwild-1"}):
        runs = [r for r in rows if r.variant == variant]
        serial_cpu = statistics.median(s.learner_cpu / s.episodes for s in serial_rows)
        cpu = statistics.median((r.learner_cpu + r.actor_cpu) / r.episodes for r in runs)
        # a child's CPU is all playing; the run's process also keeps the books: what it spent beyond
        # playing its share at the children's cost per episode
        play = statistics.median(r.actor_cpu / (r.episodes * (1 - r.parent_share)) for r in runs)
        bookkeeping = statistics.median(max(0.0, r.learner_cpu / r.episodes - r.parent_share * play) for r in runs)
        more = statistics.median(r.episodes / s.episodes for r in runs for s in serial_rows if s.seed == r.seed)
        print(
            f"\n{variant}: CPU per episode {cpu * 1e3:.3f} ms, {cpu / serial_cpu:.2f}x serial ({serial_cpu * 1e3:.3f} ms); "
            f"playing {play * 1e3:.3f} ms, the parent's bookkeeping {bookkeeping * 1e3:.3f} ms; episodes {more:.2f}x serial"
        )
        print("  on paper, one core per actor-learner, the episodes needed as measured at N = 2 (larger N unmeasured):")
        for n in (2, 4, 16, 64):
            rate = min(n / play, 1 / bookkeeping if bookkeeping > 0 else float("inf"))
            print(f"  N = {n:>2}: {rate * serial_cpu / more:5.2f}x the serial run's speed to the stopping rule")


def summarise(rows: list[Measured]) -> None:
    """Median ratios, and the speed-up curve that the measured costs imply."""
    by_variant: dict[str, list[float]] = {}
    serial_rows = [r for r in rows if r.variant == "serial"]
    for r in rows:
        if r.variant == "serial":
            continue
        same = [s for s in serial_rows if s.seed == r.seed]
        # pair each variant run with the serial run of its repetition (the one measured just before it)
        before = [s for s in same if rows.index(s) < rows.index(r)]
        if before:
            by_variant.setdefault(r.variant, []).append(r.wall / before[-1].wall)
    print("\nmedian wall time against the serial run of the same repetition:")
    for variant, ratios in by_variant.items():
        print(f"  {variant:<22} {statistics.median(ratios):.2f}x  (of {len(ratios)}: {', '.join(f'{x:.2f}' for x in ratios)})")
    if serial_rows:
        hogwild_model(rows, serial_rows)
        pairs = [r for r in rows if r.variant == "serial-pair"]
        if pairs:
            alone = statistics.median(s.learner_cpu / s.episodes for s in serial_rows)
            both = statistics.median(r.learner_cpu / r.episodes for r in pairs)
            print(f"\nserial-pair: two serial runs side by side, sharing nothing: CPU per episode {both * 1e3:.3f} ms, "
                  f"{both / alone:.2f}x one alone ({alone * 1e3:.3f} ms): what two busy processes cost each other here")
    rounds = [r for r in rows if r.variant.startswith("rounds") and r.learner_share is not None]
    if rounds and serial_rows:
        learner_per_episode = statistics.median(r.learner_cpu / r.episodes for r in rounds)
        actor_per_episode = statistics.median(r.actor_cpu / r.episodes for r in rounds)
        actor_busy_per_episode = statistics.median(r.actor_busy / r.episodes for r in rounds)
        serial_per_episode = statistics.median(s.learner_cpu / s.episodes for s in serial_rows)
        bottleneck = actor_per_episode / learner_per_episode if learner_per_episode > 0 else float("inf")
        print(
            f"\nCPU per episode (medians): serial {serial_per_episode * 1e3:.2f} ms; with actors the learner "
            f"{learner_per_episode * 1e3:.2f} ms and an actor {actor_per_episode * 1e3:.2f} ms "
            f"(busy {actor_busy_per_episode * 1e3:.2f} ms of wall time here, sharing the cores)"
        )
        print(f"the learner bounds the throughput at 1 / {learner_per_episode * 1e3:.2f} ms: with one core per process,")
        print(f"N actors give min(N / {actor_per_episode * 1e3:.2f} ms, 1 / {learner_per_episode * 1e3:.2f} ms) episodes/s;")
        print(f"the learner becomes the bottleneck at N = {bottleneck:.1f} actors")
        for n in (1, 2, 4, 8, 16, 32, 64):
            rate = min(n / actor_per_episode, 1 / learner_per_episode)
            print(f"  N = {n:>2}: {rate * serial_per_episode:5.2f}x the serial run's episodes per second")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--part", choices=("wide", "dqn", "deep", "all"), default="all",
                   help="deep: dqn on scenes/deep.toml (about 9 minutes a serial run; not in all)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--actors", type=int, default=2)
    p.add_argument("--publish-every", type=int, nargs="+", default=[8])
    p.add_argument("--overlap", action="store_true", help="also measure rounds handed out before the last is applied")
    p.add_argument("--unshared", action="store_true", help="also measure rounds whose actors keep what they simulate to themselves")
    p.add_argument("--apex", action="store_true", help="also measure rounds with Ape-X's spread of epsilon over the actors")
    p.add_argument("--no-ray", action="store_true")
    p.add_argument("--only", nargs="+", metavar="VARIANT", help="measure only these variants (and serial), e.g. hogwild hogwild-a3c")
    args = p.parse_args()
    print(where("not pinned: the actors use every core"))
    if args.part in ("wide", "all"):
        part("scenes/wide.toml", load_scene(WIDE), load_learn(WIDE), "qlearning", args)
    if args.part in ("dqn", "all"):
        scene = dataclasses.replace(load_scene(None), observation="features")
        part("default scene, feature view", scene, LearnConfig(), "dqn", args)
    if args.part == "deep":
        part("scenes/deep.toml", load_scene(DEEP), load_learn(DEEP), "dqn", args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
