"""What one training run holds in memory, as it grows: resident memory beside the sizes of what grows.

Run:  python bench/bench_memory.py                                        (deep scene, dqn, seed 0, to the rule)
      python bench/bench_memory.py --config scenes/wide.toml --agent qlearning --every 5000

Every ``--every`` episodes it prints the process's resident memory (and its peak),
the transitions the model keeps as objects (``cache_size``; past ``CACHE_LIMIT``
the oldest half are dropped, living on as compact records), the states the learner
learnt from (``len(values)``) and, for a function learner, the rows its tried-pairs
memory holds. Memory is the kernel's count (``/proc/self/statm`` and ``getrusage``), so it includes
what the allocators keep for reuse. Pinned to one CPU (bench_common).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bench_common import add_cpu_flag, pin_to_one_core, where  # noqa: E402
from process_memory import rss_now, rss_peak  # noqa: E402

from uarm_tui.learn.config import load_learn  # noqa: E402
from uarm_tui.learn.run import TrainingRun  # noqa: E402
from uarm_tui.learn.run_state import RunState  # noqa: E402
from uarm_tui.sim.factory import load_scene, make_env  # noqa: E402


def resident_mb() -> tuple[float, float]:
    """(resident now, peak resident) in MB (process_memory, as the soak benchmarks read them;
    getrusage's peak lags the current count, so the peak is at least now's, as /proc's VmHWM is)."""
    now = rss_now()
    return now / 2**20, max(now, rss_peak()) / 2**20


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default=str(ROOT / "scenes" / "deep.toml"))
    p.add_argument("--agent", default="dqn")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--every", type=int, default=3000, help="episodes between two lines")
    add_cpu_flag(p)
    args = p.parse_args()
    print(where(pin_to_one_core(args.cpu)))
    env = make_env(load_scene(args.config))
    run = TrainingRun(env, RunState(load_learn(args.config), args.seed, args.agent))
    run.optimum  # noqa: B018  (solved first, as train does)
    now, peak = resident_mb()
    print(f"start: {now:,.0f} MB resident (the libraries, the scene, its layouts solved)")
    tried = getattr(run.learner, "tried", None)
    c0 = time.process_time()
    for r in run.episodes():
        if r.episode % args.every == 0:
            now, peak = resident_mb()
            rows = "" if tried is None else f", tried-pairs rows {tried.capacity:,}"
            print(f"episode {r.episode:,}: {now:,.0f} MB resident (peak {peak:,.0f}), {env.model.cache_size:,} transitions kept, "
                  f"{len(run.values):,} states learnt from{rows}; {time.process_time() - c0:,.0f} s CPU", flush=True)
    now, peak = resident_mb()
    print(f"stopped ({run.stop_reason}) after {run.progress.episodes:,} episodes: {now:,.0f} MB resident, peak {peak:,.0f} MB, "
          f"{env.model.evicted:,} transitions dropped to records")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
