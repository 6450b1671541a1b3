"""What the dashboard was opened on: scene, settings, seed, and an optional table."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Any

from uarm_tui.learn.agents import DEFAULT_LEARNER
from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.paths import REPLAY_DIR, TABLE_DIR


@dataclasses.dataclass(frozen=True)
class DashboardContext:
    scene: SceneConfig
    learn: LearnConfig
    seed: int
    agent: str = DEFAULT_LEARNER
    loaded: Any = None  # a storage.LoadedTable to continue, or None for an empty table
    table_dir: Path = TABLE_DIR
    replay_dir: Path = REPLAY_DIR
    model: Any = None  # a SceneModel to share (its exact transition cache), e.g. between tests
    measure_qstar: bool = False  # chart the distance to Q* (computed on a thread of its own); on in `uarm-tui tui`
    config: Path | None = None  # the --config file the scene came from (it names the scene)
    view_chosen: bool = False  # the file or a table set [scene] observation: the learners are that view's

    def learners(self) -> tuple[str, ...]:
        """The learners the picker offers: every one when nobody chose the scene's view
        (``uarm-tui --agent dqn`` reads the default scene's features, so the dashboard
        switches views as the command line does), else those of the chosen view."""
        from uarm_tui.learn.agents import learner_names, learners_for

        return learners_for(self.scene.features) if self.view_chosen else learner_names()

    def scene_for(self, agent: str) -> SceneConfig:
        """The scene ``agent`` trains on: this one, or this one read with the view it
        needs (features for the function learners, the absolute view for the tables)."""
        from uarm_tui.learn.agents import learner_entry

        wants_features = learner_entry(agent).features
        if wants_features == self.scene.features or self.view_chosen:
            return self.scene
        return dataclasses.replace(self.scene, observation="features" if wants_features else "absolute")

    @functools.cached_property
    def scene_label(self) -> str:
        """The scene's name for people: ``default``, its file's name, else its digest (read once)."""
        from uarm_tui.ui.models.scene_names import scene_label

        return scene_label(self.scene, self.config)
