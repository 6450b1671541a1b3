"""One training run: the object the ``train`` command, the dashboard, sweeps and the actors share.

Its episodes, stop decision, optima, greedy tests, observers and manifest; see docs/architecture.md ("The run object").
"""

from __future__ import annotations

import dataclasses
import random
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Protocol

from uarm_tui import __version__
from uarm_tui.faults import pause_after_episode, pause_episode
from uarm_tui.learn.agents import DEFAULT_LEARNER, make_agent
from uarm_tui.learn.config import HOGWILD, LearnConfig
from uarm_tui.learn.episode import (
    Agent,
    EpisodeResult,
    RecordChoice,
    StepRecord,
    episode_seed,
    exploring_positions,
    exploring_start,
    greedy_within,
    reset_seed,
    run_episode,
)
from uarm_tui.learn.run_state import Progress, RunState
from uarm_tui.learn.run_summary import CurveCollector, EpisodeCurves, RunSummary, summarize
from uarm_tui.learn.solver import LayoutOptimum, OnSolveProgress, Optimum, solve_layouts
from uarm_tui.learn.stopping import (
    BUDGET,
    INTERRUPTED,
    LAYOUT_CHECK_EVERY,
    MAX_EPISODES,
    STOP_RULE,
    TEST_EPISODE_SEED,
    LayoutResult,
    reaches,
)
from uarm_tui.learn.storage import make_manifest
from uarm_tui.learn.values import LearnedValues
from uarm_tui.sim.factory import make_env
from uarm_tui.sim.interface import PlanningEnv

if TYPE_CHECKING:
    from uarm_tui.learn.actors.driver import ActorDriver, ActorStats
    from uarm_tui.learn.actors.hogwild import HogwildDriver
    from uarm_tui.learn.interrupt import SigintLatch
    from uarm_tui.learn.outputs import RunOutputs
    from uarm_tui.sim.config import SceneConfig

__all__ = ["RunObserver", "RunSummary", "EpisodeCurves", "TrainingRun", "run_headless"]


class RunObserver(Protocol):
    """Told about every finished training episode (before the stop decision after it)."""

    def on_episode(self, run: "TrainingRun", result: EpisodeResult) -> None: ...


class TrainingRun:
    """Trains one learner's values: from scratch, or continuing a loaded table exactly.

    ``learner_name`` names the learner; ``learner`` is the learner object."""

    def __init__(
        self,
        env: PlanningEnv,
        state: RunState,
        *,
        optimum: Optimum | None = None,
        optima: tuple[LayoutOptimum, ...] | None = None,
    ) -> None:
        self.env = env
        self.learn: LearnConfig = state.learn
        self.seed = state.seed
        self.learner_name = state.learner_name
        self.learner: Agent = make_agent(state.learner_name, state.values, self.learn, env, state.seed)
        self.progress = Progress() if state.progress is None else dataclasses.replace(state.progress)
        self.history = list(state.history)
        self.start_episode = self.progress.episodes
        self.before = dataclasses.replace(self.progress)  # the progress it started from (the summary's run_* counts)
        self.observers: list[RunObserver] = []
        self.layouts = len(env.layouts)
        self.training_layouts: tuple[int, ...] = tuple(env.training_layouts)
        if optima is None and optimum is not None and self.layouts == 1:
            info = env.layouts[0]
            optima = (LayoutOptimum(0, tuple(info["object"]), tuple(info["bin"]), optimum),)  # type: ignore[arg-type]
        self._optima = optima
        self._solve_progress: OnSolveProgress | None = None
        self._all_optimal_at: int | None = None  # the episode after which every layout was last found optimal
        self.stop_reason: str | None = state.stop_reason  # why the run stopped (a resumed table's until decided anew)
        self.stopped_by_rule = False
        # parallel actors play the episodes ([learn] actors > 1), or actor-learners on one shared table (hogwild)
        self.actors: "ActorDriver | HogwildDriver | None" = None
        if self.learn.actor_mode == HOGWILD:
            from uarm_tui.learn.actors.actor import check_actors
            from uarm_tui.learn.actors.hogwild import HogwildDriver

            check_actors(state.learner_name, self.learn)
            self.actors = HogwildDriver(self)
        elif self.learn.actors > 1:
            from uarm_tui.learn.actors.actor import check_actors
            from uarm_tui.learn.actors.driver import ActorDriver

            check_actors(state.learner_name, self.learn)
            self.actors = ActorDriver(self)

    # --- state -------------------------------------------------------------------
    @property
    def values(self) -> LearnedValues:
        """The learner's values (what the test policy, the heatmap and storage read)."""
        return self.learner.values

    @property
    def scene(self) -> "SceneConfig":
        return self.env.scene

    @property
    def optima(self) -> tuple[LayoutOptimum, ...]:
        """Every layout's exact optimum, solved once on first need (the stopping rule needs them)."""
        if self._optima is None:
            self._optima = solve_layouts(self.env, progress=self._solve_progress)
        return self._optima

    @property
    def optimum(self) -> Optimum:
        """The first layout's optimum: the stopping rule's "least number of actions"."""
        return self.optima[0].optimum

    @property
    def solved_optima(self) -> tuple[LayoutOptimum, ...] | None:
        """The optima if solved already, else ``None`` (to hand to a run of the same scene)."""
        return self._optima

    def share_optima(self, optima: tuple[LayoutOptimum, ...] | None) -> None:
        """Take another run's optima of the same scene (None: solve on first need)."""
        self._optima = optima

    def solve(self, progress: OnSolveProgress | None = None) -> Optimum:
        """The optimum, solved now if need be, reporting to ``progress`` meanwhile."""
        self._solve_progress = progress
        try:
            return self.optimum
        finally:
            self._solve_progress = None

    def next_epsilon(self) -> float:
        """The share of random actions of the next episode, as the CSV will log it
        (the schedule's, or what the learner's behaviour really uses: 0 under the bonus)."""
        return self.learner.behaviour_epsilon(self.learn.epsilon_for(self.progress.episodes + 1))

    def close(self) -> None:
        """Stop the run's actors, if any (their episodes not yet applied are dropped)."""
        if self.actors is not None:
            self.actors.close()

    def host_actors(self, pool_factory: Callable[..., Any]) -> None:
        """Where the actors run (default: local processes), e.g. Ray actors
        (:func:`uarm_tui.learn.actors.ray_actors.ray_pool`)."""
        if self.actors is None:
            raise ValueError("a serial run has no actors to host")
        self.actors.pool_factory = pool_factory

    @property
    def actor_stats(self) -> "ActorStats | None":
        """What the actors did (None: a serial run)."""
        return None if self.actors is None else self.actors.stats

    def flush(self) -> None:
        """Apply the learner's deferred update (an on-policy one defers its last): before saving."""
        self.learner.flush()

    def observe(self, *observers: RunObserver | None) -> "TrainingRun":
        self.observers.extend(o for o in observers if o is not None)
        return self

    # --- the stop decision ---------------------------------------------------------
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

    def at_limit(self) -> str | None:
        """The stop decision before the next episode (``max_episodes`` reached?)."""
        return self.after_episode(None)

    def greedy_is_optimal(self) -> bool:
        """Does the greedy policy succeed in the least actions with the best return,
        on every training layout (all but a held-out split)? Each try is bounded by
        that layout's optimum, so it costs a few cached steps per layout."""
        for opt in (self.optima[k] for k in self.training_layouts):
            layout = None if self.layouts == 1 else opt.index
            success, actions, ret = greedy_within(self.env, self.learner, opt.least_actions, layout)
            if not reaches(opt, success, actions, ret):
                return False
        return True

    def _check_due(self, k: int) -> bool:
        """Check the greedy policy after episode ``k``? Every episode on one layout
        (it is cheap); every LAYOUT_CHECK_EVERY episodes on several."""
        return self.layouts == 1 or k % LAYOUT_CHECK_EVERY == 0

    # --- episodes ------------------------------------------------------------------
    def train_episode(self, record: bool = False, on_step: Callable[[StepRecord], None] | None = None) -> EpisodeResult:
        """Play and learn from the next episode (or, with actors, learn from the next
        one they played), then count it; no observer is told, nothing is decided."""
        if self.actors is not None:
            r = self.actors.next_result(on_step)
            if r is None:  # nothing may be played: only at max_episodes, which after_episode stops first
                raise RuntimeError("no episode left to apply")
            return self._count(r)
        k = self.progress.episodes + 1
        rng = random.Random(episode_seed(self.seed, k))
        start = None if self.layouts == 1 else reset_seed(self.seed, k)  # one layout: nothing to draw
        gripper = exploring_start(self.seed, k, self.learn.exploring_starts, exploring_positions(self.env, self.learn))
        r = run_episode(
            self.env, self.learner, k, self.learn.epsilon_for(k), rng, record=record, on_step=on_step, reset_seed=start,
            gripper=gripper,
        )
        return self._count(r)

    def _count(self, r: EpisodeResult) -> EpisodeResult:
        """Count episode ``r`` (the next one): a first success, and whether the
        greedy policy has become optimal (checked when due)."""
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

    def run_one(
        self, record: bool = False, on_step: Callable[[StepRecord], None] | None = None, rule: bool = True
    ) -> tuple[EpisodeResult, str | None]:
        """Play and learn from the next episode, tell the observers; returns it and the
        stop decision (``rule`` False: the stopping rule no longer stops this run)."""
        r = self.train_episode(record=record, on_step=on_step)
        for o in self.observers:
            o.on_episode(self, r)
        return r, self.after_episode(r, rule=rule)

    def episodes(
        self, budget: int | None = None, record: RecordChoice | None = None, interrupted: Callable[[], bool] = lambda: False
    ) -> Iterator[EpisodeResult]:
        """Episodes until a stop (``stop_reason`` says which): the stopping rule,
        ``max_episodes``, the ``budget``, or ``interrupted()`` after an episode (asked
        once the consumer has handled it). ``record(k)``: does episode k keep its steps?"""
        ran = 0
        if self.after_episode(None, budget_used=budget is not None and budget <= 0) is not None:
            return
        actors = self.actors
        if actors is not None:  # they are handed episodes ahead: say which ones to record, and where to stop
            actors.record = record
            actors.limit = min(self.learn.max_episodes, self.progress.episodes + budget) if budget is not None else self.learn.max_episodes
        pause_at = pause_episode()
        while True:
            k = self.progress.episodes + 1
            r = self.train_episode(record=bool(record and record(k)))
            ran += 1
            for o in self.observers:
                o.on_episode(self, r)
            yield r
            if pause_at == r.episode:
                pause_after_episode(interrupted)
            # Ctrl-C with actors: finish applying the round that has come back, then stop
            stop_now = interrupted() and (actors is None or actors.round_done)
            if self.after_episode(r, budget_used=budget is not None and ran >= budget, interrupted=stop_now) is not None:
                return

    def test_episode(self, record: bool = False, layout: int | None = None) -> EpisodeResult:
        """One greedy episode (from ``layout``, default the first): no exploration,
        ties to the lowest index, no learning."""
        rng = random.Random(episode_seed(self.seed, TEST_EPISODE_SEED))
        if layout is None and self.layouts > 1:
            layout = 0
        return run_episode(self.env, self.learner, 0, 0.0, rng, learn=False, greedy=True, record=record, layout=layout)

    def test_layouts(self, layouts: "list[int] | None" = None) -> list[LayoutResult]:
        """The greedy policy on each layout (default: all), against each one's optimum."""
        chosen = range(self.layouts) if layouts is None else layouts
        return [LayoutResult(self.optima[k], self.test_episode(layout=k if self.layouts > 1 else None)) for k in chosen]

    # --- the table's record --------------------------------------------------------
    def manifest(self, progress: Progress | None = None, **extra: Any) -> dict[str, Any]:
        """The one manifest builder: settings, progress (default now; a save at an
        episode boundary passes that one), stop, optimum and the history of every
        run that trained this table, this one last."""
        p = self.progress if progress is None else progress
        history = list(self.history)
        if p.episodes > self.start_episode:
            history.append({
                "episodes": [self.start_episode + 1, p.episodes], "seed": self.seed, "agent": self.learner_name,
                "learn": self.learn.to_dict(), "stop_reason": self.stop_reason, "package_version": __version__,
            })
        optima = self.solved_optima
        opt = None if optima is None else optima[0].optimum
        optimum = None if opt is None else {
            "least_actions": opt.least_actions, "best_return": opt.best_return, "actions": list(opt.actions),
        }
        if optima is not None and self.layouts > 1:
            extra.setdefault("layouts", {
                "count": len(optima), "least_actions": [o.least_actions for o in optima],
                "best_return": [o.best_return for o in optima],
            })
        if optimum is not None:  # not solved yet (a dashboard save before any episode): left out
            extra["optimum"] = optimum
        return make_manifest(
            self.scene, self.learn, self.seed, self.learner_name, dataclasses.asdict(p), self.stop_reason,
            stopped_by_rule=self.stopped_by_rule, history=history, **extra,
        )

    # --- a whole headless run ------------------------------------------------------
    def execute(
        self,
        budget: int | None = None,
        *,
        outputs: "RunOutputs | None" = None,
        latch: "SigintLatch | None" = None,
        record: RecordChoice | None = None,
        record_test: bool = False,
        keep_curves: bool = False,
        started: float | None = None,
    ) -> RunSummary:
        """Train to a stop, commit the files (if any) in order, then run the greedy
        test episode. Ctrl-C (``latch``) stops after the current episode and still
        commits; a second one inside the commit is held back until it is done."""
        started = time.perf_counter() if started is None else started
        self.optimum  # noqa: B018  (before any training: the stopping rule needs it)
        curves = CurveCollector(self.start_episode + 1) if keep_curves else None
        self.observe(outputs, curves)
        interrupted = (lambda: latch.pressed) if latch is not None else (lambda: False)
        try:
            for _ in self.episodes(budget, record=record, interrupted=interrupted):
                pass
        except BaseException:
            if outputs is not None:
                outputs.abort()
            raise
        finally:
            self.close()
        if outputs is not None:
            log = outputs.logger
            p = self.progress
            log.info(
                "stopped after episode %d: %s; %d successes in total, %d steps",
                p.episodes, self.stop_reason, p.successes, p.steps,
            )
            log.info("saving table %s (%d visited states)", outputs.paths.table, len(self.values))
            self.flush()  # an on-policy learner's deferred last update belongs in the table
            outputs.commit(self.values, self.manifest(episode_csv=outputs.files.csv.describe()), latch)
        self.flush()
        wall = time.perf_counter() - started
        test = self.test_episode(record=record_test)
        return summarize(self, test, wall, curves.curves() if curves is not None else None)


def run_headless(
    scene: "SceneConfig",
    learn: LearnConfig,
    seed: int,
    learner_name: str = DEFAULT_LEARNER,
    *,
    budget: int | None = None,
    keep_curves: bool = False,
    save_to: Path | None = None,
    force: bool = False,
    optimum: Optimum | None = None,
) -> RunSummary:
    """A whole run as a pure function of its settings (nothing shared, nothing
    printed). ``save_to`` (``NAME.npz``) also writes the table, its episode CSV
    and log there (refused if they exist, unless ``force``)."""
    from uarm_tui.learn.outputs import RunOutputs, plan_outputs

    started = time.perf_counter()
    env = make_env(scene)
    run = TrainingRun(env, RunState(learn, seed, learner_name), optimum=optimum)
    if save_to is not None:
        save_to = Path(save_to)
        paths = plan_outputs(save_to.parent, save_to.name.removesuffix(".npz"), chosen=True, force=force)
        try:
            outputs = RunOutputs(paths, actor_column=learn.actors > 1)
            return run.execute(budget, outputs=outputs, keep_curves=keep_curves, started=started)
        finally:
            paths.release()  # the name was locked from the plan to the commit
    return run.execute(budget, keep_curves=keep_curves, started=started)
