"""The training loop: episodes, the epsilon schedule and the report's stopping rule.

Stop after an episode when all four hold: at least ``min_episodes`` have run,
it succeeded, it used the least number of actions (from the exact optimum, not
a typed constant), and none of its actions was exploratory; and the greedy test
policy (ties to the lowest action) is then optimal too. The report's four
conditions alone can stop on an episode whose ties were broken at random while
the test policy, breaking them to the lowest action, loops (relative moves on
``scenes/fine.toml``, seeds 1 and 2); in the report's scene the fifth never
changed a stop. :meth:`Trainer.after_episode`
is the one place that decides a stop; the headless run and the dashboard both call it.

With random layouts (several start layouts) the rule generalises: stop when, after
``min_episodes``, the greedy policy is optimal on *every* training layout (each
layout's own least actions and best return; a held-out split is never trained
on, so never checked), exactly, every :data:`LAYOUT_CHECK_EVERY` episodes. The
report's rule is the one-layout case.
"""

from __future__ import annotations

import dataclasses
import random
from typing import Callable, Iterator

from uarm_tui.learn.agents import make_agent
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import (
    Agent,
    EpisodeResult,
    StepRecord,
    episode_seed,
    exploring_start,
    greedy_within,
    reset_seed,
    run_episode,
)
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.solver import LayoutOptimum, OnSolveProgress, Optimum, solve_layouts
from uarm_tui.sim.interface import PlanningEnv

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


@dataclasses.dataclass
class Progress:
    """Everything a resumed run needs besides the table (saved in its manifest)."""

    episodes: int = 0
    successes: int = 0
    steps: int = 0
    first_success: int | None = None
    first_optimal: int | None = None


class Trainer:
    """Runs episodes until the stopping rule, ``max_episodes`` or a budget ends it."""

    def __init__(
        self,
        env: PlanningEnv,
        learn: LearnConfig,
        seed: int,
        agent: str = "qlearning",
        table: QTable | None = None,
        progress: Progress | None = None,
        optimum: Optimum | None = None,
        optima: tuple[LayoutOptimum, ...] | None = None,
        solve_progress: OnSolveProgress | None = None,
    ) -> None:
        self.env = env
        self.learn = learn
        self.seed = seed
        self.table = table or QTable(int(env.observation_space.n), int(env.action_space.n), learn.q_init)
        self.agent: Agent = make_agent(agent, self.table, learn)
        self.progress = progress or Progress()
        self.layouts = len(env.layouts)
        self.training_layouts: tuple[int, ...] = tuple(env.training_layouts)
        if optima is None and optimum is not None and self.layouts == 1:
            info = env.layouts[0]
            optima = (LayoutOptimum(0, tuple(info["object"]), tuple(info["bin"]), optimum),)  # type: ignore[arg-type]
        self._optima = optima
        self.solve_progress = solve_progress
        self._all_optimal_at: int | None = None  # the episode after which every layout was last found optimal
        self.stop_reason: str | None = None
        self.stopped_by_rule = False

    @property
    def optima(self) -> tuple[LayoutOptimum, ...]:
        """Every layout's exact optimum, solved once on first need (the stopping rule needs them)."""
        if self._optima is None:
            self._optima = solve_layouts(self.env, progress=self.solve_progress)
        return self._optima

    @property
    def optimum(self) -> Optimum:
        """The first layout's optimum: the stopping rule's "least number of actions"."""
        return self.optima[0].optimum

    @property
    def _optimum(self) -> Optimum | None:  # solved yet? (without solving)
        return None if self._optima is None else self._optima[0].optimum

    def next_epsilon(self) -> float:
        return self.learn.epsilon_for(self.progress.episodes + 1)

    def stopping_rule(self, r: EpisodeResult) -> bool:
        if r.episode < self.learn.min_episodes:
            return False
        if self.layouts > 1:
            return self._all_optimal_at == r.episode
        report = r.success and r.explorations == 0 and r.actions == self.optimum.least_actions
        # ... and the test policy (ties to the lowest action) does it too: an episode without
        # exploration broke its ties at random, so by itself it does not show that
        return report and self.greedy_is_optimal()

    def after_episode(self, r: EpisodeResult, budget_used: bool = False) -> str | None:
        """The stop decision after training episode ``r``: :data:`STOP_RULE`, then
        :data:`BUDGET` (``budget_used``: the caller's episode budget is spent), then
        :data:`MAX_EPISODES`, or ``None`` (go on). Records it in ``stop_reason``."""
        if self.stopping_rule(r):
            self.stop_reason = STOP_RULE
            self.stopped_by_rule = True
        elif budget_used:
            self.stop_reason = BUDGET
        elif self.progress.episodes >= self.learn.max_episodes:
            self.stop_reason = MAX_EPISODES
        else:
            return None
        return self.stop_reason

    def greedy_is_optimal(self) -> bool:
        """Does the greedy policy succeed in the least actions with the best return,
        on every training layout (all but a held-out split)? Each try is bounded by
        that layout's optimum, so it costs a few cached steps per layout."""
        for opt in (self.optima[k] for k in self.training_layouts):
            layout = None if self.layouts == 1 else opt.index
            success, actions, ret = greedy_within(self.env, self.agent, opt.least_actions, layout)
            if not reaches(opt, success, actions, ret):
                return False
        return True

    def _check_due(self, k: int) -> bool:
        """Check the greedy policy after episode ``k``? Every episode on one layout
        (it is cheap); every LAYOUT_CHECK_EVERY episodes on several."""
        return self.layouts == 1 or k % LAYOUT_CHECK_EVERY == 0

    def train_episode(self, record: bool = False, on_step: Callable[[StepRecord], None] | None = None) -> EpisodeResult:
        """Play and learn from the next episode; then note a first success and
        whether the greedy policy has become optimal (checked after every episode)."""
        p = self.progress
        k = p.episodes + 1
        rng = random.Random(episode_seed(self.seed, k))
        start = None if self.layouts == 1 else reset_seed(self.seed, k)  # one layout: nothing to draw
        gripper = exploring_start(self.seed, k, self.learn.exploring_starts, self.env.start_positions)
        r = run_episode(
            self.env, self.agent, k, self.learn.epsilon_for(k), rng, record=record, on_step=on_step, reset_seed=start,
            gripper=gripper,
        )
        p.episodes = k
        p.steps += r.actions
        if r.success:
            p.successes += 1
            if p.first_success is None:
                p.first_success = k
        wanted = p.first_optimal is None or (self.layouts > 1 and k >= self.learn.min_episodes)
        if wanted and self._check_due(k) and self.greedy_is_optimal():
            self._all_optimal_at = k
            if p.first_optimal is None:
                p.first_optimal = k
        return r

    def episodes(self, budget: int | None = None, record: Callable[[int], bool] | None = None) -> Iterator[EpisodeResult]:
        """Yield episodes until a stop; ``stop_reason`` says which. ``record(k)``
        says whether episode k keeps its step records (for replays)."""
        self.stop_reason = None
        ran = 0
        while True:
            if self.progress.episodes >= self.learn.max_episodes:
                self.stop_reason = MAX_EPISODES
                return
            if budget is not None and ran >= budget:
                self.stop_reason = BUDGET
                return
            k = self.progress.episodes + 1
            r = self.train_episode(record=bool(record and record(k)))
            ran += 1
            yield r
            if self.after_episode(r, budget_used=budget is not None and ran >= budget) is not None:
                return

    def test_episode(self, learn: bool = False, record: bool = False, layout: int | None = None) -> EpisodeResult:
        """One greedy episode (from ``layout``, default the first): no exploration,
        ties to the lowest index, no learning."""
        rng = random.Random(episode_seed(self.seed, TEST_EPISODE_SEED))
        if layout is None and self.layouts > 1:
            layout = 0
        return run_episode(self.env, self.agent, 0, 0.0, rng, learn=learn, greedy=True, record=record, layout=layout)

    def test_layouts(self, layouts: "list[int] | None" = None) -> list[LayoutResult]:
        """The greedy policy on each layout (default: all), against each one's optimum."""
        chosen = range(self.layouts) if layouts is None else layouts
        return [LayoutResult(self.optima[k], self.test_episode(layout=k if self.layouts > 1 else None)) for k in chosen]
