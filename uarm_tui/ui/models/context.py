"""What the dashboard was opened on: scene, settings, seed, and an optional table."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Any

from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.paths import REPLAY_DIR, TABLE_DIR


@dataclasses.dataclass(frozen=True)
class DashboardContext:
    scene: SceneConfig
    learn: LearnConfig
    seed: int
    agent: str = "qlearning"
    loaded: Any = None  # a storage.LoadedTable to continue, or None for an empty table
    table_dir: Path = TABLE_DIR
    replay_dir: Path = REPLAY_DIR
    model: Any = None  # a SceneModel to share (its exact transition cache), e.g. between tests
    measure_qstar: bool = False  # chart the distance to Q* (computed on a thread of its own); on in `uarm-tui tui`
    config: Path | None = None  # the --config file the scene came from (it names the scene)

    @functools.cached_property
    def scene_label(self) -> str:
        """The scene's name for people: ``default``, its file's name, else its digest (read once)."""
        from uarm_tui.ui.models.scene_names import scene_label

        return scene_label(self.scene, self.config)
