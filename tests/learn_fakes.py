"""Stand-ins for the learning tests."""

from __future__ import annotations

import dataclasses

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.run_state import Progress


@dataclasses.dataclass
class FakeRun:
    """What an observer reads of a run (``learn.observed_run.ObservedRun``), and nothing else."""

    env: object
    values: QTable
    learn: LearnConfig
    progress: Progress
