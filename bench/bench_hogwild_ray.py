"""Actor-learners on Ray around a parameter server (``--hogwild --ray``): what each
part costs, and from those costs the scaling model for 4, 16 and 64 cores.

Run:  ray start --head --num-cpus 3 --port 6391 --include-dashboard false   (PYTHONPATH set to this checkout)
      python bench/bench_hogwild_ray.py --address 127.0.0.1:6391
      python bench/bench_hogwild_ray.py                       (a new local Ray instead)
      python bench/bench_hogwild_ray.py --scene scenes/wide.toml --episodes 3000 --publish-every 8 64
      python bench/bench_hogwild_ray.py --agent dqn --scene scenes/wide-features.toml --episodes 300 --publish-every 8

On a shared machine wall-time ratios say little, so it reports CPU and message
costs, each from the run that used it:

- ``actor_ms``: an actor-learner's CPU per episode (playing and learning, on its copy);
- ``parent_ms``: the run's process's CPU per episode (the serial fraction: the
  parameter server's merges and pulls, handing out, counting, the stopping rule's
  greedy check, the CSV and log rows), measured with ``time.process_time``;
- per round trip, parts of it (the main thread's CPU, ``time.thread_time``): ``server_ms``
  merging the push and making the pull, ``handout_ms`` the K assignments, ``message_ms``
  Ray's sending of the request and taking in of the reply;
- ``relay_ms``: the part spent taking in the transitions an actor-learner simulated and
  passing them on to the others (only with ``--shared``; by default each simulates its own);
- ``overhead_ms``: per round trip (one per K episodes), its wall time less the
  actor-learner's own wall time: Ray's messages and the wait for the run's process
  (wall: inflated when the machine is busy, so an upper bound);
- bytes and rows per push and per pull;
- ``ps_actor_ms``: the round trip of one push and pull to a parameter server that
  is a Ray actor of its own (the design not chosen), wall, best of a few hundred.

For ``dqn`` a push is every online weight (with the weights as last pulled) and a
pull every weight, whatever N is, so the server's work per episode does not grow
with N and the model's run's-process cost is ``parent_ms`` as measured.

The model (printed at the end): with C cores, N = C - 1 actor-learners (the run's
process has a core). An actor-learner makes an episode per ``actor_ms + overhead_ms / K``;
the run's process can take an episode per ``parent_ms`` (which holds ``server_ms / K``).
Episodes per second = min(N / (actor_ms + overhead_ms / K), 1 / parent_ms(N)) x 1000,
against 1000 / serial_ms for the serial run, where the server's share of parent_ms
grows with N (each push is pulled by the N - 1 others: :func:`model`); and the bytes
per second the run's process must take in and send out.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bench_common import where  # noqa: E402

from uarm_tui.learn.actors.parameter_server import ParameterServer  # noqa: E402
from uarm_tui.learn.actors.ray_hogwild import RayHogwildDriver  # noqa: E402
from uarm_tui.learn.config import load_learn  # noqa: E402
from uarm_tui.learn.outputs import RunOutputs, plan_outputs  # noqa: E402
from uarm_tui.learn.run import TrainingRun  # noqa: E402
from uarm_tui.learn.run_state import RunState  # noqa: E402
from uarm_tui.sim.factory import load_scene, make_env  # noqa: E402

CORES = (4, 16, 64)


@dataclasses.dataclass(frozen=True)
class Costs:
    n: int
    k: int
    episodes: int
    actor_ms: float
    parent_ms: float
    server_ms: float
    relay_ms: float
    handout_ms: float
    message_ms: float
    overhead_ms: float
    push_bytes: float
    pull_bytes: float
    push_rows: float
    pull_rows: float
    relay_bytes: float
    table_rows: int  # rows in the table at the end: what a pull can hold at most
    network: bool = False  # dqn: every push and pull is the whole network


def settings(args: argparse.Namespace, n: int, k: int) -> tuple[Any, Any]:
    scene = load_scene(args.scene)
    learn = load_learn(args.scene)
    learn = dataclasses.replace(learn, actors=n, actor_mode="hogwild", publish_every=k,
                                max_episodes=args.episodes, min_episodes=args.episodes)  # the rule off: every run the same length
    return scene, learn


def with_files(run: TrainingRun, out: Path, name: str, learn: Any) -> RunOutputs:
    return RunOutputs(plan_outputs(out, name, chosen=True, force=True), actor_column=learn.actors > 1)


def serial_ms(args: argparse.Namespace, out: Path) -> float:
    """The serial run's CPU per episode (what an episode costs one process, files included)."""
    scene, learn = settings(args, 1, 1)
    learn = dataclasses.replace(learn, actor_mode="rounds")
    run = TrainingRun(make_env(scene), RunState(learn, args.seed, args.agent))
    run.optima  # solved before the clock starts
    cpu = time.process_time()
    summary = run.execute(args.episodes, outputs=with_files(run, out, "serial", learn))
    return 1000 * (time.process_time() - cpu) / summary.episodes


def measure(args: argparse.Namespace, n: int, k: int, out: Path) -> tuple[Costs, Any]:
    scene, learn = settings(args, n, k)
    run = TrainingRun(make_env(scene), RunState(learn, args.seed, args.agent))
    run.actors = driver = RayHogwildDriver(run, args.address)
    driver.share_simulated = args.shared
    run.optima
    driver._start()  # Ray reached and the actor-learners started before the clock starts
    cpu = time.process_time()
    summary = run.execute(args.episodes, outputs=with_files(run, out, f"n{n}k{k}", learn))
    parent = time.process_time() - cpu
    s = driver.stats
    trips = s.round_trips or 1
    costs = Costs(
        n, k, summary.episodes, 1000 * s.cpu_seconds / max(1, s.played), 1000 * parent / summary.episodes,
        1000 * s.server_cpu / trips, 1000 * s.relay_cpu / trips, 1000 * s.handout_cpu / trips,
        1000 * s.message_cpu / trips, 1000 * max(0.0, s.round_trip_seconds - s.busy_seconds) / trips,
        s.push_bytes / trips, s.pull_bytes / trips, s.pushed_rows / trips, s.pulled_rows / trips, s.relay_bytes / trips,
        len(run.values), args.agent == "dqn",
    )
    return costs, driver


def ps_actor_ms(driver: RayHogwildDriver, reps: int) -> float:
    """A push and a pull through a parameter server that is a Ray actor (best of ``reps``)."""
    import ray

    from uarm_tui.learn.qtable import QTable

    table = driver.trainer.learner.values
    server = ParameterServer(table, driver.n)
    states = sorted(table.rows)[: max(1, int(driver.stats.pushed_rows / max(1, driver.stats.round_trips)))]
    push = _push_of(table, states)

    class Remote:
        def __init__(self, rows: dict[int, list[float]], shape: tuple[int, int, float], n: int) -> None:
            t = QTable(*shape)
            t.rows = rows
            self.server = ParameterServer(t, n)

        def push_pull(self, actor: int, push: Any) -> Any:
            self.server.merge(actor, push)
            return self.server.pull(actor)

    remote = ray.remote(num_cpus=0)(Remote).remote(table.published(None), (table.n_states, table.n_actions, table.q_init), driver.n)
    ray.get(remote.push_pull.remote(0, push))
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        ray.get(remote.push_pull.remote(0, push))
        best = min(best, time.perf_counter() - t0)
    ray.kill(remote)
    del server
    return 1000 * best


def _push_of(table: Any, states: list[int]) -> Any:
    from uarm_tui.learn.actors.parameter_server import rows_of

    rows = {s: list(table.rows[s]) for s in states}
    return rows_of(rows, table.n_actions, rows)


def model(c: Costs, serial: float, cores: int) -> dict[str, Any]:
    """Episodes per second on ``cores`` cores from one run's costs (see the module's docstring).

    The run's process's per-episode work is a fixed part (counting, the CSV, the greedy
    check, the hand-out, Ray's messages: ``parent_ms`` less ``server_ms / K``) and the
    parameter server's, which grows with N: a push's rows are merged once, and sent in
    the pulls of the N - 1 others, less what they would pull anyway (``u``: the share
    measured at this run's N; 1 at N = 1); a pull never holds more rows than the table
    has (``table_rows``)."""
    n = cores - 1
    if c.network:
        per_actor = c.actor_ms + c.overhead_ms / c.k
        rate = min(n / per_actor, 1 / c.parent_ms)
        return {
            "cores": cores, "actor_learners": n, "parent_ms_per_episode": round(c.parent_ms, 4),
            "episodes_per_s": round(1000 * rate, 1), "speed_up": round(rate * serial, 2),
            "bound": "actor-learners" if n / per_actor < 1 / c.parent_ms else "run's process",
            "MB_per_s_at_parent": round(1000 * rate * (c.push_bytes + c.pull_bytes) / c.k / 1e6, 2),
        }
    rows = max(c.push_rows, 1e-9)
    u = min(1.0, c.pull_rows / (rows * (c.n - 1))) if c.n > 1 else 1.0
    per_row = c.server_ms / (c.push_rows + c.pull_rows) if c.push_rows + c.pull_rows else 0.0
    fixed = max(0.0, c.parent_ms - c.server_ms / c.k)
    pulled = min(rows * u * (n - 1), float(c.table_rows))
    parent = fixed + per_row * (rows + pulled) / c.k
    per_actor = c.actor_ms + c.overhead_ms / c.k
    actors_rate, parent_rate = n / per_actor, 1 / parent
    rate = min(actors_rate, parent_rate)
    row_bytes = c.push_bytes / rows if c.push_rows else 0.0
    bytes_per_episode = (c.push_bytes + row_bytes / 2 * pulled + c.relay_bytes) / c.k  # a pulled row has no base
    return {
        "cores": cores, "actor_learners": n, "parent_ms_per_episode": round(parent, 4), "episodes_per_s": round(1000 * rate, 1),
        "speed_up": round(rate * serial, 2), "bound": "actor-learners" if actors_rate < parent_rate else "run's process",
        "MB_per_s_at_parent": round(1000 * rate * bytes_per_episode / 1e6, 2),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--address", default="local", help="a Ray cluster (HOST:PORT, auto) or local (a new local Ray)")
    p.add_argument("--scene", default=None, help="a scene file (default: the default scene)")
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--agent", default="qlearning", help="a learner whose actor-learners share their values (qlearning, dqn, ...)")
    p.add_argument("--actors", type=int, nargs="+", default=[1, 2])
    p.add_argument("--publish-every", type=int, nargs="+", default=[1, 8, 64])
    p.add_argument("--reps", type=int, default=300, help="round trips timed to the Ray-actor parameter server")
    p.add_argument("--shared", action="store_true", help="actor-learners hand each other what they simulate, through the run's process")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    import logging

    import ray

    # one Ray session for every run (the driver uses it as it finds it and leaves it running)
    if args.address == "local":
        ray.init(num_cpus=max(args.actors) + 1, include_dashboard=False, logging_level=logging.ERROR, log_to_driver=False)
    else:
        ray.init(address=args.address, logging_level=logging.ERROR, log_to_driver=False)
    print(where(f"not pinned; Ray: {args.address} ({int(ray.cluster_resources().get('CPU', 0))} CPUs)"))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        serial = serial_ms(args, out)
        print(f"serial: {serial:.4f} ms CPU per episode ({args.episodes} episodes, files included)")
        rows, hop = [], None
        for n in args.actors:
            for k in args.publish_every:
                costs, driver = measure(args, n, k, out)  # its run closed it (Ray left running)
                if args.agent != "dqn" and (hop is None or n == max(args.actors)):
                    hop = ps_actor_ms(driver, args.reps)
                rows.append(costs)
                print(json.dumps(dataclasses.asdict(costs)) if args.json else
                      f"N={n} K={k}: actor {costs.actor_ms:.4f} ms/ep, parent {costs.parent_ms:.4f} ms/ep "
                      f"(per trip: server {costs.server_ms:.3f}, hand-out {costs.handout_ms:.3f}, Ray messages {costs.message_ms:.3f}, "
                      f"relay {costs.relay_ms:.3f} ms), overhead {costs.overhead_ms:.2f} ms/trip, "
                      f"push {costs.push_bytes:,.0f} B ({costs.push_rows:.1f} rows), pull {costs.pull_bytes:,.0f} B "
                      f"({costs.pull_rows:.1f} rows), relayed transitions {costs.relay_bytes:,.0f} B; table {costs.table_rows:,} rows")
        if hop is not None:
            print(f"a parameter server as a Ray actor of its own: {hop:.3f} ms per push and pull (one more hop per round trip)")
        print("model (C cores, C - 1 actor-learners; costs from the largest N measured):")
        top = max(c.n for c in rows)
        for c in (c for c in rows if c.n == top):
            for cores in CORES:
                print(f"  K={c.k}", json.dumps(model(c, serial, cores)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
