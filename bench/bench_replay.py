"""Recording overhead: the default training run (seed 0) with and without a ReplayRecorder.

Run:  python bench/bench_replay.py             (about 20 seconds)
      python bench/bench_replay.py --repeat 3  (quicker, noisier)

Both variants do exactly what ``uarm-tui train`` does around the recorder: run
episodes until the stopping rule, then one greedy test episode. The recorded
variant wires the recorder in as ``train`` does (``wants`` decides which
episodes keep step records, ``after_episode`` saves the first success, the
first optimal greedy episode and ``--record-every`` episodes, and the final
test is recorded and saved). The exact optimum is computed once up front and
given to both, so only recording differs.

A third variant keeps the step records but saves nothing, to show where the
overhead goes. Two settings, each the best (and median) of ``--repeat``
alternating runs:

* cold: a fresh environment per run, empty transition cache: what a
  ``uarm-tui train`` invocation sees (physics dominates);
* warm: every transition already cached, so the learning loop itself is all
  that is timed: the worst case for the relative overhead.

Wall time is what a user waits; CPU time of this process is printed too
because it barely moves when other jobs share the machine (it leaves out
the few fsync waits of the saves, a millisecond or two).

The floor (issue 4): recording the default few episodes adds < 10 % (cold).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.solver import solve
from uarm_tui.learn.run import TrainingRun
from uarm_tui.replay.recorder import ReplayRecorder
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel
from uarm_tui.learn.run_state import RunState

FLOOR = 0.10


def train_plain(env: PickPlaceEnv, optimum) -> dict:
    trainer = TrainingRun(env, RunState(LearnConfig(), 0), optimum=optimum)
    for _ in trainer.episodes():
        pass
    trainer.test_episode()
    return {"episodes": trainer.progress.episodes}


def train_kept(env: PickPlaceEnv, optimum, directory: Path, every: int | None) -> dict:
    """The breakdown: step records kept exactly as with a recorder, but nothing saved."""
    learn = LearnConfig()
    trainer = TrainingRun(env, RunState(learn, 0), optimum=optimum)
    rec = ReplayRecorder(directory, scene=env.scene, learn=learn, seed=0, agent="qlearning", every=every)
    for _ in trainer.episodes(record=lambda k: rec.wants(k, trainer.progress.first_success is not None)):
        pass
    trainer.test_episode(record=True)
    return {}


def train_recorded(env: PickPlaceEnv, optimum, directory: Path, every: int | None) -> dict:
    learn = LearnConfig()
    trainer = TrainingRun(env, RunState(learn, 0), optimum=optimum)
    rec = ReplayRecorder(directory, scene=env.scene, learn=learn, seed=0, agent="qlearning", every=every)
    kept = 0

    def wants(k: int) -> bool:
        nonlocal kept
        w = rec.wants(k, trainer.progress.first_success is not None)
        kept += w
        return w

    for r in trainer.episodes(record=wants):
        rec.after_episode(trainer, r)
    rec.save(trainer.test_episode(record=True), "test", episode=trainer.progress.episodes)
    return {
        "episodes": trainer.progress.episodes,
        "kept": kept,
        "saved": len(rec.saved),
        "bytes": sum(p.stat().st_size for p in rec.saved),
    }


def timed(fn: Callable[[], dict]) -> tuple[tuple[float, float], dict]:
    """(wall seconds, CPU seconds of this process), and what ``fn`` returned."""
    w0, c0 = time.perf_counter(), time.process_time()
    info = fn()
    return (time.perf_counter() - w0, time.process_time() - c0), info


def measure(make_env: Callable[[], PickPlaceEnv], optimum, repeat: int, every: int | None) -> tuple[dict[str, list[tuple[float, float]]], dict]:
    times: dict[str, list[tuple[float, float]]] = {"plain": [], "kept": [], "recorded": []}
    info: dict = {}
    for i in range(repeat):
        with tempfile.TemporaryDirectory() as d:
            names = list(times)
            order = names if i % 2 == 0 else names[::-1]  # alternate, so drift hits all alike
            for which in order:
                out = Path(d) / f"{which}{i}"
                if which == "plain":
                    t, _ = timed(lambda: train_plain(make_env(), optimum))
                elif which == "kept":
                    t, _ = timed(lambda: train_kept(make_env(), optimum, out, every))
                else:
                    t, info = timed(lambda: train_recorded(make_env(), optimum, out, every))
                times[which].append(t)
    return times, info


def report(name: str, times: dict[str, list[tuple[float, float]]]) -> tuple[float, float]:
    """Print one setting; return the overhead (best of runs) in wall time and in CPU time."""
    out = []
    for clock, i in (("wall", 0), ("cpu", 1)):
        plain, kept, recorded = ([t[i] for t in times[k]] for k in ("plain", "kept", "recorded"))
        best = min(recorded) / min(plain) - 1.0
        median = statistics.median(recorded) / statistics.median(plain) - 1.0
        keeping = min(kept) / min(plain) - 1.0
        print(
            f"{name:4s} {clock:4s}  without recorder: best {min(plain):.3f} s, median {statistics.median(plain):.3f} s | "
            f"with: best {min(recorded):.3f} s, median {statistics.median(recorded):.3f} s | "
            f"overhead {best:+.1%} (best), {median:+.1%} (median); keeping step records alone {keeping:+.1%}"
        )
        out.append(best)
    return out[0], out[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="runs of each variant per setting (default 7)")
    ap.add_argument("--every", type=int, default=None, help="also record every Nth episode (default: off, as train)")
    args = ap.parse_args(argv)
    print(f"python {sys.version.split()[0]}; default scene and learning settings, seed 0; {args.repeat} runs each")
    optimum = solve(PickPlaceEnv())
    cold, info = measure(PickPlaceEnv, optimum, args.repeat, args.every)
    warm_model = SceneModel()
    train_plain(PickPlaceEnv(model=warm_model), optimum)  # fill the cache with every transition of the run
    warm, _ = measure(lambda: PickPlaceEnv(model=warm_model), optimum, args.repeat, args.every)
    print(
        f"recorded run: {info['episodes']} episodes, {info['kept']} kept step records "
        f"(until the first success{'' if args.every is None else f', and every {args.every}th'}), "
        f"{info['saved']} replays saved, {info['bytes']} bytes"
    )
    wall, cpu = report("cold", cold)
    report("warm", warm)
    for clock, overhead in (("wall", wall), ("cpu", cpu)):
        verdict = "PASS" if overhead < FLOOR else "FAIL"
        print(f"floor: recording adds < {FLOOR:.0%} to a training run (cold, best of runs, {clock} time): {overhead:+.1%} -> {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
