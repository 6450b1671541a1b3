"""What a finished run reports (``train --json``, a sweep's ``results.csv``) and
the per-episode series kept for figures."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, Protocol

from uarm_tui.learn.episode import EpisodeResult
from uarm_tui.learn.run_state import Progress
from uarm_tui.learn.solver import Optimum
from uarm_tui.learn.stopping import LayoutResult, reaches
from uarm_tui.learn.storage import table_checksum
from uarm_tui.learn.values import LearnedValues

if TYPE_CHECKING:
    from uarm_tui.learn.actors.driver import ActorStats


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

    def on_episode(self, run: Any, r: EpisodeResult) -> None:
        self.rows.append((r.success, r.reward, r.actions, r.explorations))

    def curves(self) -> EpisodeCurves:
        cols = tuple(zip(*self.rows)) if self.rows else ((), (), (), ())
        return EpisodeCurves(self.first, *(tuple(c) for c in cols))  # type: ignore[arg-type]


@dataclasses.dataclass(frozen=True)
class RunSummary:
    """What a finished run reports (``train --json``, sweeps' ``results.csv``).

    ``agent`` is the learner's name: the column's name in both outputs."""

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
    # what ``visited_states`` counts: exact states, or on a continuous scene (where none
    # repeats) the distinct views from the gripper a function learner first tried
    visited_what: str = dataclasses.field(default="states", compare=False)

    def row(self) -> dict[str, object]:
        """Every field but ``test`` and ``curves``, JSON-safe."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in ("test", "curves", "actor_report")}


class FinishedRun(Protocol):
    """What a summary reads of a finished run (``learn.run.TrainingRun`` is one; a
    Protocol, as the run imports this module)."""

    seed: int
    learner_name: str
    progress: Progress
    start_episode: int
    stop_reason: str | None
    stopped_by_rule: bool
    layouts: int
    before: Progress

    @property
    def optimum(self) -> Optimum: ...
    @property
    def values(self) -> LearnedValues: ...
    @property
    def scene(self) -> Any: ...
    @property
    def actor_stats(self) -> "ActorStats | None": ...
    def test_layouts(self, layouts: "list[int] | None" = None) -> list[LayoutResult]: ...


VIEWS = "views from the gripper"


def summarize(run: FinishedRun, test: EpisodeResult, wall_time: float, curves: EpisodeCurves | None = None) -> RunSummary:
    """The summary of a finished ``run`` whose greedy test episode was ``test``."""
    p, before, opt = run.progress, run.before, run.optimum
    if run.layouts == 1:
        optimal = int(reaches(opt, test.success, test.actions, test.reward))
    else:
        optimal = sum(r.optimal for r in run.test_layouts())
    stats = run.actor_stats
    return RunSummary(
        seed=run.seed, agent=run.learner_name, episodes=p.episodes, successes=p.successes, steps=p.steps,
        run_episodes=p.episodes - before.episodes, run_successes=p.successes - before.successes,
        run_steps=p.steps - before.steps, first_episode=run.start_episode + 1,
        first_success=p.first_success, first_optimal=p.first_optimal,
        stop_reason=str(run.stop_reason), stopped_by_rule=run.stopped_by_rule,
        greedy_success=test.success, greedy_actions=test.actions, greedy_return=float(test.reward),
        greedy_optimal=optimal == run.layouts,
        least_actions=opt.least_actions, best_return=opt.best_return,
        layouts=run.layouts, optimal_layouts=optimal, visited_states=len(run.values),
        table_checksum=table_checksum(run.values), wall_time=round(wall_time, 4), test=test, curves=curves,
        actor_report=None if stats is None else stats.report(wall_time),
        visited_what=VIEWS if run.scene.continuous else "states",
    )
