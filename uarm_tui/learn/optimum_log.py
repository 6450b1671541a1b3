"""``NAME.optimum.csv``: how far a run is from the truth, every N episodes (``train --qstar-every N``).

Each row: the episode, whether the greedy policy is optimal (it succeeds taking a
Q*-optimal action in every state it passes through, from every start layout) and
the largest |Q - Q*| over the state-action pairs that greedy policy uses. Q* comes
from value iteration over the simulator's exact model (``learn.qstar``): the
solver's oracle, used here for measurement only; no learner reads it. Computing
it the first time costs physics for every reachable pair (about 10 s on the
default scene), which is why this file is opt-in. It is streamed and committed
with the table, its CSV and log (and covers the episodes of the run that wrote it).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from uarm_tui.atomic import StreamingFile
from uarm_tui.learn.qstar import QStar, distance, greedy_optimal

if TYPE_CHECKING:
    from uarm_tui.learn.episode import EpisodeResult
    from uarm_tui.learn.observed_run import ObservedRun

OPTIMUM_SUFFIX = ".optimum.csv"
OPTIMUM_HEADER = "episode,greedy_optimal,q_distance\n"


def optimum_path(table_path: Path) -> Path:
    return table_path.with_name(table_path.stem + OPTIMUM_SUFFIX)


class OptimumLog:
    """An observer writing one row every ``every`` episodes."""

    def __init__(self, target: Path, every: int) -> None:
        self.every = every
        self.file = StreamingFile(target)
        self.file.write(OPTIMUM_HEADER)
        self._qstars: list[QStar] | None = None

    def _truth(self, run: "ObservedRun") -> list[QStar]:
        if self._qstars is None:
            env, discount = run.env, run.learn.discount
            starts = [env.start_obs] if len(env.layouts) == 1 else [env.layout_start_obs(k) for k in range(len(env.layouts))]
            self._qstars = [QStar.compute(env, discount, start=s) for s in starts]
        return self._qstars

    def row(self, run: "ObservedRun", episode: int) -> str:
        env, values, discount = run.env, run.values, run.learn.discount
        qstars = self._truth(run)
        optimal = all(greedy_optimal(values, env, discount, q) for q in qstars)
        gap = max(distance(values, env, discount, q) for q in qstars)
        return f"{episode},{int(optimal)},{gap:.12g}\n"

    def on_episode(self, run: "ObservedRun", result: "EpisodeResult") -> None:
        if result.episode % self.every == 0:
            self.file.write(self.row(run, result.episode))
