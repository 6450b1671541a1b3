"""What an observer of a training run reads of it (``learn.run.RunObserver``).

The observers that write a run's files (``learn.outputs``, ``learn.optimum_log``)
take this protocol rather than ``learn.run.TrainingRun``, which imports them:
so no import, not even a type-only one, runs back up to the run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run_state import Progress
    from uarm_tui.learn.values import LearnedValues
    from uarm_tui.sim.interface import PlanningEnv


class ObservedRun(Protocol):
    """A training run as its observers see it (``TrainingRun`` is one)."""

    @property
    def env(self) -> "PlanningEnv": ...

    @property
    def values(self) -> "LearnedValues": ...

    @property
    def learn(self) -> "LearnConfig": ...

    @property
    def progress(self) -> "Progress": ...
