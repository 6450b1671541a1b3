"""Dashboard soak: ten minutes of full-speed training in the real app, headless,
with key latency and memory sampled every 30 seconds.

Run:  python bench/bench_ui_soak.py                    (10 minutes)
      python bench/bench_ui_soak.py --minutes 1 --every 10   (quick look)

The training screen of ``uarm_tui.ui.app.UarmApp`` runs under ``App.run_test()``
(a 120x40 headless terminal, everything drawn as for a user), training at full
speed with the stopping rule held off, so it never stops by itself. Every
``--every`` seconds it presses the heatmap view key ``v`` ``--presses`` times
(at random moments) and times, for each press, the key reaching its handler and
the heatmap being redrawn; and it reads the process's resident set
(/proc/self/statm), the number of live Python objects, and the chart window.

It must stay responsive (the dashboard's own floor is 0.1 s per key) and its
memory bounded: after the warm-up the resident set must stop growing, however
many episodes have run.
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import random
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path



from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from key_latency import KeyProbe
from process_memory import rss_now

SIZE = (120, 40)
LATENCY_FLOOR = 0.1
def ms(xs: list[float]) -> str:
    return f"median {statistics.median(xs) * 1000:5.1f} ms, max {max(xs) * 1000:6.1f} ms"


async def soak(minutes: float, every: float, presses: int, seed: int) -> list[dict]:
    config = LearnConfig(min_episodes=10**8, max_episodes=10**8)
    work = Path(tempfile.mkdtemp(prefix="uarm-ui-soak-"))
    app = UarmApp(DashboardContext(SceneConfig(), config, 0, table_dir=work / "tables", replay_dir=work / "replays"))
    rng = random.Random(seed)
    samples: list[dict] = []
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        screen = app.screen
        probe = KeyProbe(app)
        screen.action_toggle()  # full speed
        t0 = time.perf_counter()
        last_t, last_episodes = t0, 0
        end = t0 + minutes * 60
        print(f"{'time':>6} {'episodes':>10} {'episodes/s':>10} {'RSS':>10} {'objects':>9} {'chart':>6}  key -> handler / -> heatmap redrawn")
        while True:
            next_sample = min(end, time.perf_counter() + every)
            handled, drawn = [], []
            slots = sorted(rng.uniform(0, max(0.0, next_sample - time.perf_counter() - 1.0)) for _ in range(presses))
            start = time.perf_counter()
            for at in slots:
                await asyncio.sleep(max(0.0, start + at - time.perf_counter()))
                to_handler, to_drawn = await probe.press()
                handled.append(to_handler)
                drawn.append(to_drawn)
            await asyncio.sleep(max(0.0, next_sample - time.perf_counter()))
            now = time.perf_counter()
            episodes = screen.session.progress.episodes
            sample = {
                "t": now - t0, "episodes": episodes, "rate": (episodes - last_episodes) / max(now - last_t, 1e-9),
                "rss": rss_now(), "objects": len(gc.get_objects()), "chart": len(screen.history.episodes),
                "handled": handled, "drawn": drawn, "states": len(screen.session.run_.values),
            }
            samples.append(sample)
            last_t, last_episodes = now, episodes
            print(f"{sample['t']:>5.0f}s {episodes:>10,} {sample['rate']:>10,.0f} {sample['rss'] / 2**20:>7.1f} MiB "
                  f"{sample['objects']:>9,} {sample['chart']:>6}  {ms(handled)} / {ms(drawn)}", flush=True)
            if now >= end:
                break
        screen.session.close()
    shutil.rmtree(work, ignore_errors=True)
    return samples


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="how long to train (default 10)")
    ap.add_argument("--every", type=float, default=30.0, help="seconds between samples (default 30)")
    ap.add_argument("--presses", type=int, default=5, help="key presses per sample (default 5)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the press timing")
    args = ap.parse_args(argv)
    print(f"dashboard soak: {args.minutes:g} min of full-speed training, terminal {SIZE[0]}x{SIZE[1]}, "
          f"{args.presses} key presses every {args.every:g} s")
    samples = asyncio.run(soak(args.minutes, args.every, args.presses, args.seed))
    handled = [x for s in samples for x in s["handled"]]
    drawn = [x for s in samples for x in s["drawn"]]
    first = samples[min(1, len(samples) - 1)]  # after the warm-up (physics filling its cache)
    last = samples[-1]
    hours = max((last["t"] - first["t"]) / 3600, 1e-9)
    print()
    print(f"episodes: {last['episodes']:,} in {last['t']:.0f} s ({last['episodes'] / last['t']:,.0f} per second); "
          f"visited states {last['states']}; chart window {last['chart']} episodes")
    print(f"key latency over {len(handled)} presses: to the handler {ms(handled)}; to the redrawn heatmap {ms(drawn)} "
          f"(floor {LATENCY_FLOOR * 1000:.0f} ms: {'met' if max(drawn) < LATENCY_FLOOR else 'NOT met'})")
    growth = last["rss"] - first["rss"]
    print(f"RSS from {first['t']:.0f} s to {last['t']:.0f} s: {first['rss'] / 2**20:.1f} -> {last['rss'] / 2**20:.1f} MiB "
          f"({growth / 2**20:+.2f} MiB, {growth / 2**20 / hours:+.1f} MiB per hour, "
          f"{growth / max(last['episodes'] - first['episodes'], 1):+.2f} bytes per episode); "
          f"live objects {first['objects']:,} -> {last['objects']:,}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
