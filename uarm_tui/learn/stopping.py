"""The stop decision's words: why a run stopped, when an episode is optimal.

The reasoning behind the stopping rule is in docs/architecture.md ("The stopping rule").
"""

from __future__ import annotations

import dataclasses

from uarm_tui.learn.episode import EpisodeResult
from uarm_tui.learn.solver import LayoutOptimum, Optimum

STOP_RULE = "stopping_rule"
MAX_EPISODES = "max_episodes"
BUDGET = "episode_budget"
INTERRUPTED = "interrupted"
TEST_EPISODE_SEED = 0  # the greedy test's generator: episode_seed(seed, 0); it draws nothing when greedy
LAYOUT_CHECK_EVERY = 100  # episodes between exact checks of the greedy policy on every layout


def reaches(optimum: Optimum | LayoutOptimum, success: bool, actions: int, ret: float) -> bool:
    """Is an episode optimal: a success in the least actions with the best return?"""
    return success and actions == optimum.least_actions and ret >= optimum.best_return


@dataclasses.dataclass(frozen=True)
class LayoutResult:
    """The greedy policy on one layout, against that layout's own optimum."""

    optimum: LayoutOptimum
    result: EpisodeResult

    @property
    def optimal(self) -> bool:
        r = self.result
        return reaches(self.optimum, r.success, r.actions, r.reward)

    @property
    def extra_actions(self) -> int | None:
        return self.result.actions - self.optimum.least_actions if self.result.success else None
