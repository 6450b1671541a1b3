"""One training run: the object that the ``train`` command, the dashboard and sweeps share.

A :class:`TrainingRun` owns a :class:`~uarm_tui.learn.trainer.Trainer` (the
episodes and the stop decision) and is what every user outside ``learn``
talks to (its values, progress, optima, greedy tests), the observers that watch each episode (the
CSV and log, the replay recorder, a progress bar, a dashboard publisher), the
history and manifest of the table it trains, and, for a headless run, the
interrupt latch and the commit order of its files (:meth:`TrainingRun.execute`).
:func:`run_headless` is the whole of a run as a pure function of
(scene, settings, seed, agent), for sweeps.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Protocol

from uarm_tui import __version__
from uarm_tui.faults import pause_after_episode, pause_episode
from uarm_tui.learn.agents import DEFAULT_LEARNER
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import Agent, EpisodeResult, StepRecord
from uarm_tui.learn.run_state import Progress, RunState
from uarm_tui.learn.solver import LayoutOptimum, OnSolveProgress, Optimum
from uarm_tui.learn.storage import make_manifest, table_checksum
from uarm_tui.learn.trainer import LayoutResult, Trainer, reaches
from uarm_tui.learn.values import LearnedValues
from uarm_tui.sim.factory import make_env
from uarm_tui.sim.interface import PlanningEnv

if TYPE_CHECKING:
    from uarm_tui.learn.actors.driver import ActorStats
    from uarm_tui.learn.interrupt import SigintLatch
    from uarm_tui.learn.outputs import RunOutputs
    from uarm_tui.sim.config import SceneConfig


class RunObserver(Protocol):
    """Told about every finished training episode (before the stop decision after it)."""

    def on_episode(self, run: "TrainingRun", result: EpisodeResult) -> None: ...


@dataclasses.dataclass(frozen=True)
class EpisodeCurves:
    """Per-episode series of a run (for figures): index i is episode first + i."""

    first: int
    success: tuple[bool, ...]
    reward: tuple[float, ...]
    actions: tuple[int, ...]
    explorations: tuple[int, ...]


class CurveCollector:
    """An observer keeping the per-episode series (only when asked: it grows per episode)."""

    def __init__(self, first: int) -> None:
        self.first = first
        self.rows: list[tuple[bool, float, int, int]] = []

    def on_episode(self, run: "TrainingRun", r: EpisodeResult) -> None:
        self.rows.append((r.success, r.reward, r.actions, r.explorations))

    def curves(self) -> EpisodeCurves:
        cols = tuple(zip(*self.rows)) if self.rows else ((), (), (), ())
        return EpisodeCurves(self.first, *(tuple(c) for c in cols))  # type: ignore[arg-type]


@dataclasses.dataclass(frozen=True)
class RunSummary:
    """What a finished run reports (``train --json``, sweeps' ``results.csv``)."""

    seed: int
    agent: str
    episodes: int  # in total, including a resumed table's
    successes: int
    steps: int
    run_episodes: int  # in this run
    run_successes: int
    run_steps: int
    first_episode: int
    first_success: int | None
    first_optimal: int | None
    stop_reason: str
    stopped_by_rule: bool
    greedy_success: bool
    greedy_actions: int
    greedy_return: float
    greedy_optimal: bool
    least_actions: int
    best_return: float
    layouts: int  # start layouts of the scene (1 when fixed)
    optimal_layouts: int  # on how many of them the final greedy policy is optimal
    visited_states: int
    table_checksum: str
    wall_time: float
    test: EpisodeResult = dataclasses.field(repr=False, compare=False)
    curves: EpisodeCurves | None = dataclasses.field(default=None, repr=False, compare=False)
    # parallel actors: how many, where, the work shared (None: a serial run)
    actor_report: dict[str, Any] | None = dataclasses.field(default=None, repr=False, compare=False)

    def row(self) -> dict[str, object]:
        """Every field but ``test`` and ``curves``, JSON-safe."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in ("test", "curves", "actor_report")}


class TrainingRun:
    """Trains one table: from scratch, or continuing a loaded one exactly."""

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
        self.agent = state.agent  # the learner's name
        self.trainer = Trainer(env, state, optimum=optimum, optima=optima)
        self.history = list(state.history)
        self.start_episode = self.trainer.progress.episodes
        self._before = dataclasses.replace(self.trainer.progress)
        self.observers: list[RunObserver] = []

    # --- state -------------------------------------------------------------------
    @property
    def values(self) -> LearnedValues:
        return self.trainer.values

    @property
    def learner(self) -> Agent:
        """The agent object (``agent`` is its name)."""
        return self.trainer.agent

    @property
    def progress(self) -> Progress:
        return self.trainer.progress

    @property
    def optimum(self) -> Optimum:
        return self.trainer.optimum

    @property
    def optima(self) -> tuple[LayoutOptimum, ...]:
        """Every layout's exact optimum (solved on first need)."""
        return self.trainer.optima

    @property
    def solved_optima(self) -> tuple[LayoutOptimum, ...] | None:
        """The optima if solved already, else ``None`` (to hand to a run of the same scene)."""
        return self.trainer.solved_optima

    def share_optima(self, optima: tuple[LayoutOptimum, ...] | None) -> None:
        self.trainer.share_optima(optima)

    def solve(self, progress: OnSolveProgress | None = None) -> Optimum:
        """The optimum, solved now if need be, reporting to ``progress`` meanwhile."""
        self.trainer.solve_progress = progress
        try:
            return self.trainer.optimum
        finally:
            self.trainer.solve_progress = None

    @property
    def layouts(self) -> int:
        return self.trainer.layouts

    @property
    def stop_reason(self) -> str | None:
        return self.trainer.stop_reason

    @property
    def stopped_by_rule(self) -> bool:
        return self.trainer.stopped_by_rule

    def next_epsilon(self) -> float:
        """The share of random actions of the next episode, as the CSV will log it
        (the schedule's, or what the learner's behaviour really uses: 0 under the bonus)."""
        return self.learner.behaviour_epsilon(self.trainer.next_epsilon())

    def close(self) -> None:
        """Stop the run's actors, if any (their episodes not yet applied are dropped)."""
        self.trainer.close()

    def host_actors(self, pool_factory: Callable[..., Any]) -> None:
        """Where the actors run (default: local processes), e.g. Ray actors
        (:func:`uarm_tui.learn.actors.ray_actors.ray_pool`)."""
        if self.trainer.actors is None:
            raise ValueError("a serial run has no actors to host")
        self.trainer.actors.pool_factory = pool_factory

    @property
    def actor_stats(self) -> "ActorStats | None":
        """What the actors did (None: a serial run)."""
        return None if self.trainer.actors is None else self.trainer.actors.stats

    def flush(self) -> None:
        """Apply the learner's deferred update (an on-policy one defers its last): before saving."""
        self.trainer.agent.flush()

    def test_episode(self, record: bool = False, layout: int | None = None) -> EpisodeResult:
        return self.trainer.test_episode(record=record, layout=layout)

    def test_layouts(self, layouts: "list[int] | None" = None) -> list[LayoutResult]:
        return self.trainer.test_layouts(layouts)

    def at_limit(self) -> str | None:
        """The stop decision before the next episode (``max_episodes`` reached?)."""
        return self.trainer.after_episode(None)

    @property
    def scene(self) -> "SceneConfig":
        return self.env.scene

    def observe(self, *observers: RunObserver | None) -> "TrainingRun":
        self.observers.extend(o for o in observers if o is not None)
        return self

    # --- episodes ------------------------------------------------------------------
    def run_one(
        self, record: bool = False, on_step: Callable[[StepRecord], None] | None = None, rule: bool = True
    ) -> tuple[EpisodeResult, str | None]:
        """Play and learn from the next episode; returns it and the stop decision
        (``rule`` False: the stopping rule no longer stops this run)."""
        r = self.trainer.train_episode(record=record, on_step=on_step)
        for o in self.observers:
            o.on_episode(self, r)
        return r, self.trainer.after_episode(r, rule=rule)

    def episodes(
        self, budget: int | None = None, record: Callable[[int], bool] | None = None, interrupted: Callable[[], bool] = lambda: False
    ) -> Iterator[EpisodeResult]:
        """Episodes until a stop (``stop_reason`` says which): the stopping rule,
        ``max_episodes``, the ``budget``, or ``interrupted()`` after an episode."""
        pause_at = pause_episode()
        for r in self.trainer.episodes(budget, record=record, interrupted=interrupted):
            for o in self.observers:
                o.on_episode(self, r)
            yield r
            if pause_at == r.episode:
                pause_after_episode(interrupted)

    # --- the table's record --------------------------------------------------------
    def manifest(self, progress: Progress | None = None, **extra: Any) -> dict[str, Any]:
        """The one manifest builder: settings, progress (default now; a save at an
        episode boundary passes that one), stop, optimum and the history of every
        run that trained this table, this one last."""
        p = self.progress if progress is None else progress
        history = list(self.history)
        if p.episodes > self.start_episode:
            history.append({
                "episodes": [self.start_episode + 1, p.episodes], "seed": self.seed, "agent": self.agent,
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
            self.scene, self.learn, self.seed, self.agent, dataclasses.asdict(p), self.stop_reason,
            stopped_by_rule=self.stopped_by_rule, history=history, **extra,
        )

    def summary(self, test: EpisodeResult, wall_time: float, curves: EpisodeCurves | None = None) -> RunSummary:
        p, before, opt = self.progress, self._before, self.optimum
        if self.layouts == 1:
            optimal = int(reaches(opt, test.success, test.actions, test.reward))
        else:
            optimal = sum(r.optimal for r in self.test_layouts())
        return RunSummary(
            seed=self.seed, agent=self.agent, episodes=p.episodes, successes=p.successes, steps=p.steps,
            run_episodes=p.episodes - before.episodes, run_successes=p.successes - before.successes,
            run_steps=p.steps - before.steps, first_episode=self.start_episode + 1,
            first_success=p.first_success, first_optimal=p.first_optimal,
            stop_reason=str(self.stop_reason), stopped_by_rule=self.stopped_by_rule,
            greedy_success=test.success, greedy_actions=test.actions, greedy_return=float(test.reward),
            greedy_optimal=optimal == self.layouts,
            least_actions=opt.least_actions, best_return=opt.best_return,
            layouts=self.layouts, optimal_layouts=optimal, visited_states=len(self.values),
            table_checksum=table_checksum(self.values), wall_time=round(wall_time, 4), test=test, curves=curves,
            actor_report=None if self.actor_stats is None else self.actor_stats.report(wall_time),
        )

    # --- a whole headless run ------------------------------------------------------
    def execute(
        self,
        budget: int | None = None,
        *,
        outputs: "RunOutputs | None" = None,
        latch: "SigintLatch | None" = None,
        record: Callable[[int], bool] | None = None,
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
        return self.summary(test, wall, curves.curves() if curves is not None else None)


def run_headless(
    scene: "SceneConfig",
    learn: LearnConfig,
    seed: int,
    agent: str = DEFAULT_LEARNER,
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
    run = TrainingRun(env, RunState(learn, seed, agent), optimum=optimum)
    if save_to is not None:
        save_to = Path(save_to)
        paths = plan_outputs(save_to.parent, save_to.name.removesuffix(".npz"), chosen=True, force=force)
        try:
            outputs = RunOutputs(paths, actor_column=learn.actors > 1)
            return run.execute(budget, outputs=outputs, keep_curves=keep_curves, started=started)
        finally:
            paths.release()  # the name was locked from the plan to the commit
    return run.execute(budget, keep_curves=keep_curves, started=started)
