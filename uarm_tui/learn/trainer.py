"""The training loop: episodes, the epsilon schedule and the report's stopping rule.

Stop after an episode when all four hold: at least ``min_episodes`` have run,
it succeeded, it used the least number of actions (from the exact optimum, not
a typed constant), and none of its actions was exploratory; and the greedy test
policy (ties to the lowest action) is then optimal too. The report's four
conditions alone can stop on an episode whose ties were broken at random while
the test policy, breaking them to the lowest action, loops (relative moves on
``scenes/fine.toml``, seeds 1 and 2); in the report's scene the fifth never
changed a stop. :meth:`Trainer.after_episode`
is the one place that decides a stop (and the only one that sets ``stop_reason``
or reads ``max_episodes``); the headless run, the dashboard and the race all call it.

With random layouts (several start layouts) the rule generalises: stop when, after
``min_episodes``, the greedy policy is optimal on *every* training layout (each
layout's own least actions and best return; a held-out split is never trained
on, so never checked), exactly, every :data:`LAYOUT_CHECK_EVERY` episodes. The
report's rule is the one-layout case.
"""

from __future__ import annotations

import dataclasses
import random
from typing import TYPE_CHECKING, Callable, Iterator

from uarm_tui.learn.agents import make_agent
from uarm_tui.learn.config import HOGWILD, LearnConfig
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
from uarm_tui.learn.run_state import Progress, RunState
from uarm_tui.learn.solver import LayoutOptimum, OnSolveProgress, Optimum, solve_layouts
from uarm_tui.learn.values import LearnedValues
from uarm_tui.sim.interface import PlanningEnv

if TYPE_CHECKING:
    from uarm_tui.learn.actors.driver import ActorDriver
    from uarm_tui.learn.actors.hogwild import HogwildDriver
    from uarm_tui.learn.actors.hogwild import HogwildDriver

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


class Trainer:
    """Runs episodes until the stopping rule, ``max_episodes`` or a budget ends it."""

    def __init__(
        self,
        env: PlanningEnv,
        state: RunState,
        *,
        optimum: Optimum | None = None,
        optima: tuple[LayoutOptimum, ...] | None = None,
        solve_progress: OnSolveProgress | None = None,
    ) -> None:
        self.env = env
        self.learn: LearnConfig = state.learn
        self.seed = state.seed
        self.agent: Agent = make_agent(state.agent, state.values, self.learn, env, state.seed)
        self.progress = Progress() if state.progress is None else dataclasses.replace(state.progress)
        self.layouts = len(env.layouts)
        self.training_layouts: tuple[int, ...] = tuple(env.training_layouts)
        if optima is None and optimum is not None and self.layouts == 1:
            info = env.layouts[0]
            optima = (LayoutOptimum(0, tuple(info["object"]), tuple(info["bin"]), optimum),)  # type: ignore[arg-type]
        self._optima = optima
        self.solve_progress = solve_progress
        self._all_optimal_at: int | None = None  # the episode after which every layout was last found optimal
        self.stop_reason: str | None = state.stop_reason  # why the run stopped (a resumed table's until decided anew)
        self.stopped_by_rule = False
        # parallel actors play the episodes ([learn] actors > 1), or actor-learners on one shared table (hogwild)
        self.actors: "ActorDriver | HogwildDriver | None" = None
        if self.learn.actor_mode == HOGWILD:
            from uarm_tui.learn.actors.actor import check_actors
            from uarm_tui.learn.actors.hogwild import HogwildDriver

            check_actors(state.agent, self.learn)
            self.actors = HogwildDriver(self)
        elif self.learn.actors > 1:
            from uarm_tui.learn.actors.actor import check_actors
            from uarm_tui.learn.actors.driver import ActorDriver

            check_actors(state.agent, self.learn)
            self.actors = ActorDriver(self)

    def close(self) -> None:
        """Stop the actors, if any (a serial trainer holds nothing to release)."""
        if self.actors is not None:
            self.actors.close()

    @property
    def values(self) -> LearnedValues:
        """The learner's values (what the test policy, the heatmap and storage read)."""
        return self.agent.values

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
    def solved_optima(self) -> tuple[LayoutOptimum, ...] | None:
        """The optima if solved already (``None``: not yet; nothing is solved here)."""
        return self._optima

    def share_optima(self, optima: tuple[LayoutOptimum, ...] | None) -> None:
        """Take another trainer's optima of the same scene (None: solve on first need)."""
        self._optima = optima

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

    def after_episode(
        self, r: EpisodeResult | None, budget_used: bool = False, interrupted: bool = False, rule: bool = True
    ) -> str | None:
        """The stop decision after training episode ``r`` (``None``: before an
        episode, when only the limits apply): :data:`STOP_RULE` (unless ``rule`` is
        False: a dashboard trains on past it), then :data:`INTERRUPTED` (Ctrl-C),
        then :data:`BUDGET` (``budget_used``: the caller's episode budget is spent),
        then :data:`MAX_EPISODES`, or ``None`` (go on). Records it in
        ``stop_reason``; before an episode, only a stop is recorded (a resumed
        table keeps its own until an episode runs)."""
        if r is not None and self.stopping_rule(r):
            self.stopped_by_rule = True
            if rule:
                return self._decided(STOP_RULE)
        if interrupted:
            return self._decided(INTERRUPTED)
        if budget_used:
            return self._decided(BUDGET)
        if self.progress.episodes >= self.learn.max_episodes:
            return self._decided(MAX_EPISODES)
        return self._decided(None) if r is not None else None

    def _decided(self, reason: str | None) -> str | None:
        self.stop_reason = reason
        return reason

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
        """Play and learn from the next episode (or, with actors, learn from the next
        one they played); then note a first success and whether the greedy policy
        has become optimal (checked after every episode)."""
        if self.actors is not None:
            r = self.actors.next_result(on_step)
            if r is None:  # nothing may be played: only at max_episodes, which after_episode stops first
                raise RuntimeError("no episode left to apply")
            return self._count(r)
        k = self.progress.episodes + 1
        rng = random.Random(episode_seed(self.seed, k))
        start = None if self.layouts == 1 else reset_seed(self.seed, k)  # one layout: nothing to draw
        gripper = exploring_start(self.seed, k, self.learn.exploring_starts, self.env.start_positions)
        r = run_episode(
            self.env, self.agent, k, self.learn.epsilon_for(k), rng, record=record, on_step=on_step, reset_seed=start,
            gripper=gripper,
        )
        return self._count(r)

    def _count(self, r: EpisodeResult) -> EpisodeResult:
        """Count episode ``r`` (the next one) and check the greedy policy if due."""
        p = self.progress
        k = r.episode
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

    def episodes(
        self,
        budget: int | None = None,
        record: Callable[[int], bool] | None = None,
        interrupted: Callable[[], bool] = lambda: False,
    ) -> Iterator[EpisodeResult]:
        """Yield episodes until a stop; ``stop_reason`` says which. ``record(k)``
        says whether episode k keeps its step records (for replays); ``interrupted()``
        is asked after each episode, once the consumer has handled it."""
        ran = 0
        if self.after_episode(None, budget_used=budget is not None and budget <= 0) is not None:
            return
        actors = self.actors
        if actors is not None:  # they are handed episodes ahead: say which ones to record, and where to stop
            actors.record = record
            actors.limit = min(self.learn.max_episodes, self.progress.episodes + budget) if budget is not None else self.learn.max_episodes
        while True:
            k = self.progress.episodes + 1
            r = self.train_episode(record=bool(record and record(k)))
            ran += 1
            yield r
            # Ctrl-C with actors: finish applying the round that has come back, then stop
            stop_now = interrupted() and (actors is None or actors.round_done)
            if self.after_episode(r, budget_used=budget is not None and ran >= budget, interrupted=stop_now) is not None:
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
