"""Actors on Ray: the same run (``train --actors 2``, one seed) on local processes, on
a new local Ray (``--ray``) and on a separate Ray cluster started here with
``ray start --head`` (``--ray auto``, with ``RAY_ADDRESS`` naming that cluster),
in one run.

Prints each one's wall time (the command's own, start-up included, and the run's
``wall_time`` from its JSON) as a ratio of the local processes' measured here, and
checks that all three saved the same table (its values' checksum, and its manifest
but for ``created``) and the same episode CSV, byte for byte. Exit status 1 if not.

    python bench/bench_actors_ray.py                                   # default scene, 2,000 episodes
    python bench/bench_actors_ray.py --config scenes/wide.toml --episodes 3000
    python bench/bench_actors_ray.py --rounds 3                        # best of 3 interleaved rounds

The cluster is this benchmark's own (a free port, its own temp dir), started
with ``--block`` in a session of its own and stopped by signalling that session
whatever happens: never ``ray stop``, which stops every Ray on the machine,
other users' included. Other jobs on the machine skew every figure: the load
average is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from uarm_tui.learn.storage import load_table, table_checksum


def load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def saved(out: Path) -> tuple[bytes, str, dict]:
    """The run's CSV bytes, its table's checksum (the values' bytes) and its manifest but for ``created``."""
    (csv,) = out.glob("*.episodes.csv")
    (table,) = out.glob("*.npz")
    loaded = load_table(table)
    manifest = dict(loaded.manifest)
    manifest.pop("created")
    return csv.read_bytes(), table_checksum(loaded.values), manifest


def train(flags: list[str], out: Path, env: dict[str, str]) -> tuple[float, dict]:
    command = [sys.executable, "-m", "uarm_tui", "train", *flags, "--out-dir", str(out), "--no-replays", "--json"]
    t0 = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)}: exit {done.returncode}: {done.stderr.strip()[-400:]}")
    return wall, json.loads(done.stdout)


class Cluster:
    """A Ray head of our own: ``ray start --head --block`` in a session of its own."""

    def __init__(self, cpus: int) -> None:
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths must fit 107 bytes
        ray = str(Path(sys.executable).with_name("ray"))
        env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
        self.process = subprocess.Popen(
            [ray, "start", "--head", "--block", "--port", str(self.port), "--num-cpus", str(cpus),
             "--include-dashboard=false", "--disable-usage-stats", "--temp-dir", self.temp],
            start_new_session=True, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        )
        deadline = time.monotonic() + 120
        while True:
            if self.process.poll() is not None:
                raise SystemExit(f"ray start --head exited with {self.process.returncode}")
            status = subprocess.run([ray, "status", "--address", self.address], capture_output=True, env=env)
            if status.returncode == 0:
                return
            if time.monotonic() > deadline:
                raise SystemExit("the Ray head did not come up in 120 s")
            time.sleep(1)

    def stop(self) -> None:
        """Stop every process of its session (SIGTERM, then SIGKILL after 5 s: `ray start --block`
        can take longer than 30 s to stop its children once they have run work)."""
        for sig, wait in ((signal.SIGTERM, 5), (signal.SIGKILL, 10)):
            try:
                os.killpg(self.process.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.process.wait(wait)
            except subprocess.TimeoutExpired:
                continue
            if not _session_alive(self.process.pid):
                break
        try:
            os.killpg(self.process.pid, signal.SIGKILL)  # anything of its session still there
        except ProcessLookupError:
            pass


def _session_alive(sid: int) -> bool:
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid and fields[0] != "Z":
                return True
    return False


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default=None, help="a scene file (default: the default scene)")
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--actors", type=int, default=2)
    p.add_argument("--rounds", type=int, default=1, help="interleaved rounds; the best of each is reported")
    args = p.parse_args()
    flags = ["--actors", str(args.actors), "--episodes", str(args.episodes), "--seed", str(args.seed)]
    if args.config:
        flags += ["--config", args.config]
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    env.pop("RAY_ADDRESS", None)
    print(f"load average before: {load()}; {os.cpu_count()} CPUs; uarm-tui train {' '.join(flags)}")
    cluster = None
    best: dict[str, tuple[float, float]] = {}
    results: dict[str, tuple] = {}
    try:
        t0 = time.perf_counter()
        cluster = Cluster(max(args.actors, os.cpu_count() or 1))
        print(f"ray start --head: {time.perf_counter() - t0:.1f} s to come up at {cluster.address}")
        joined = dict(env, RAY_ADDRESS=cluster.address)  # what `--ray auto` joins (never another user's cluster)
        hosts = {"local processes": ([], env), "new local Ray": (["--ray"], env), "Ray cluster": (["--ray", "auto"], joined)}
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(args.rounds):
                for name, (extra, environment) in hosts.items():
                    out = Path(tmp) / f"{name.replace(' ', '-')}-{r}"
                    wall, report = train(flags + extra, out, environment)
                    results.setdefault(name, saved(out))
                    if saved(out) != results[name]:
                        print(f"{name}: round {r + 1} saved a different run from round 1")
                        return 1
                    prev = best.get(name, (float("inf"), float("inf")))
                    best[name] = (min(prev[0], wall), min(prev[1], report["wall_time"]))
                    print(f"  round {r + 1}, {name}: {wall:.2f} s; actors: {report['actors']['where']}, "
                          f"restarts {report['actors']['restarts']}")
    finally:
        if cluster is not None:
            t0 = time.perf_counter()
            cluster.stop()
            print(f"the cluster's processes stopped: {not _session_alive(cluster.process.pid)} "
                  f"({time.perf_counter() - t0:.1f} s)")
    ref_wall, ref_run = best["local processes"]
    print(f"{'host':<16} {'command s':>10} {'x local':>8} {'run s':>8} {'x local':>8}")
    for name, (wall, run) in best.items():
        print(f"{name:<16} {wall:>10.2f} {wall / ref_wall:>8.2f} {run:>8.2f} {run / ref_run:>8.2f}")
    same = all(v == results["local processes"] for v in results.values())
    print(f"same table and CSV on all three: {same}")
    print(f"load average after: {load()}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
