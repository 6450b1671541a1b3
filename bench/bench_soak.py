"""Soak: a 200,000-episode ``uarm-tui train`` run, and its memory at checkpoints.

Run:  python bench/bench_soak.py                       (200,000 episodes; a few minutes)
      python bench/bench_soak.py --episodes 20000 --checkpoints 2000,10000,20000   (quick)
      python bench/bench_soak.py --no-tracemalloc      (only the resident set size; faster)

The real ``train`` command runs in-process (``uarm_tui.cli.main``), with the
stopping rule held off (``--min-episodes`` = ``--max-episodes`` =
``--episodes``: it can fire only at the last one) so it trains exactly that many episodes, recording replays and streaming the
episode CSV and the run log to disk as usual. At each checkpoint it prints:

* the episodes run and the visited states (the Q-table's rows);
* Python heap in use (tracemalloc, current and peak since the previous
  checkpoint) and the process's resident set (current, from /proc/self/statm,
  and peak, ``ru_maxrss``; with tracemalloc on, these include tracemalloc's own
  bookkeeping, so use ``--no-tracemalloc`` for clean RSS figures);
* the bytes the CSV and the log have streamed to disk meanwhile.

Memory must be bounded by the visited states, never by the episode count: after
the states stop growing the heap must stop growing too. The last lines give the
growth between the second checkpoint and the last, per 1,000 episodes, next to
what keeping one CSV row per episode in memory would cost (for scale).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

from process_memory import rss_now, rss_peak

from uarm_tui.atomic import is_temporary
from uarm_tui.cli import main as cli_main
from uarm_tui.learn import episode_log as records_mod

def mib(n: float) -> str:
    return f"{n / 2**20:8.2f} MiB"


def streamed_bytes(directory: Path) -> int:
    """What the run has written to its CSV and log so far (their temporary files)."""
    total = 0
    for p in directory.iterdir():
        if is_temporary(p) and (".episodes.csv" in p.name or ".log" in p.name):
            total += p.stat().st_size
    return total


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=200_000)
    ap.add_argument("--checkpoints", default="10000,50000,100000,200000", help="comma-separated episode numbers")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-tracemalloc", action="store_true", help="measure only the resident set (tracemalloc slows Python ~2x)")
    ap.add_argument("--keep", action="store_true", help="keep the output directory (table, CSV, log, replays)")
    ap.add_argument("--top", type=int, default=5, help="with tracemalloc: the N source lines whose memory grew most between the last two checkpoints")
    args = ap.parse_args(argv)
    checkpoints = sorted({int(c) for c in args.checkpoints.split(",") if c and int(c) <= args.episodes} | {args.episodes})
    traced = not args.no_tracemalloc

    out = Path(tempfile.mkdtemp(prefix="uarm-soak-"))
    rows: list[dict] = []
    t0 = time.perf_counter()
    original = records_mod.RunFiles.episode

    def episode(self, result, progress):  # the per-episode hook of the real command
        original(self, result, progress)
        if result.episode in checkpoints:
            cur, peak = tracemalloc.get_traced_memory() if traced else (0, 0)
            rows.append({
                "episode": result.episode, "states": pending_states.get(result.episode), "heap": cur, "heap_peak": peak,
                "rss": rss_now(), "rss_peak": rss_peak(), "disk": streamed_bytes(out), "t": time.perf_counter() - t0,
            })
            print(_row(rows[-1], traced), flush=True)
            if traced and args.top:  # kept on disk: a snapshot in memory would be counted at the next checkpoint
                path = out / f"heap-{result.episode}.snapshot"
                snapshot = tracemalloc.take_snapshot()
                snapshot.dump(str(path))
                del snapshot
                tracemalloc.reset_peak()  # the snapshot's own memory is not the run's
                snapshots.append(path)
                del snapshots[:-2]

    # the table's size at a checkpoint (train_episode finishes an episode just before it is recorded)
    import uarm_tui.learn.run as trainer_mod

    original_run_one = trainer_mod.TrainingRun.train_episode

    def run_one(self, *a, **k):
        r = original_run_one(self, *a, **k)
        if r.episode in checkpoints:
            pending_states[r.episode] = len(self.values)
        return r

    pending_states: dict[int, int] = {}
    snapshots: list = []
    records_mod.RunFiles.episode = episode
    trainer_mod.TrainingRun.train_episode = run_one
    print(f"soak: uarm-tui train, seed {args.seed}, {args.episodes:,} episodes (stopping rule held off), "
          f"outputs in {out}, tracemalloc {'on' if traced else 'off'}")
    print(f"{'episode':>8} {'states':>7} {'heap now':>13} {'heap peak':>13} {'RSS now':>13} {'RSS peak':>13} {'CSV+log on disk':>16} {'time':>8}")
    if traced:
        tracemalloc.start()
    try:
        n = str(args.episodes)
        rc = cli_main([
            "train", "--seed", str(args.seed), "--episodes", n, "--max-episodes", n, "--min-episodes", n,
            "--out-dir", str(out), "--replays-dir", str(out / "replays"), "--quiet", "--name", "soak",
        ])
    finally:
        records_mod.RunFiles.episode = original
        trainer_mod.TrainingRun.train_episode = original_run_one
        if traced:
            tracemalloc.stop()
    assert rc == 0, rc
    print()
    csv = out / "soak.episodes.csv"
    print(f"files: table {(out / 'soak.npz').stat().st_size:,} B, CSV {csv.stat().st_size:,} B "
          f"({sum(1 for _ in csv.open()) - 1:,} rows), log {(out / 'soak.log').stat().st_size:,} B")
    if len(rows) >= 3:
        a, b = rows[1], rows[-1]
        span = (b["episode"] - a["episode"]) / 1000
        per_row = csv.stat().st_size / args.episodes
        key = "heap" if traced else "rss"
        growth = b[key] - a[key]
        print(f"growth from episode {a['episode']:,} to {b['episode']:,} ({'Python heap' if traced else 'RSS'}): "
              f"{growth / 1024:+.1f} KiB = {growth / span / 1024:+.3f} KiB per 1,000 episodes; "
              f"visited states {a['states']} -> {b['states']}")
        print(f"for scale: keeping each episode's CSV row in memory would add ~{per_row * 1000 / 1024:.1f} KiB per 1,000 episodes "
              f"({per_row * (b['episode'] - a['episode']) / 2**20:.1f} MiB over that span)")
    if len(snapshots) == 2:
        print("largest heap growth between the last two checkpoints, by source line:")
        ignore = [tracemalloc.Filter(False, tracemalloc.__file__), tracemalloc.Filter(False, __file__)]
        first, last = (tracemalloc.Snapshot.load(str(p)).filter_traces(ignore) for p in snapshots)
        for stat in last.compare_to(first, "lineno")[: args.top]:
            print(f"  {stat.size_diff / 1024:+8.1f} KiB  {stat.count_diff:+6d} blocks  {stat.traceback[0]}")
    print(f"wall time {time.perf_counter() - t0:.1f} s")
    if args.keep:
        print(f"outputs kept in {out}")
    else:
        shutil.rmtree(out, ignore_errors=True)
    return 0


def _row(r: dict, traced: bool) -> str:
    states = "?" if r["states"] is None else str(r["states"])
    heap = mib(r["heap"]) if traced else "-".rjust(13)
    heap_peak = mib(r["heap_peak"]) if traced else "-".rjust(13)
    return (f"{r['episode']:>8,} {states:>7} {heap:>13} {heap_peak:>13} {mib(r['rss']):>13} {mib(r['rss_peak']):>13} "
            f"{r['disk'] / 1024:>12.0f} KiB {r['t']:>7.1f}s")


if __name__ == "__main__":
    sys.exit(main())
