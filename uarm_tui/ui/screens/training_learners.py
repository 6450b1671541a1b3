"""The training screen's learners: switch to another (an empty table, or a dashboard on the
view it reads), or race several (a part of :class:`~.training.TrainingScreen`)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from textual.screen import Screen

from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import learners_for
from uarm_tui.learn.run_state import RunState
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.screens.dialogs import LearnerPicker, RacePicker
from uarm_tui.ui.screens.training_tables import NEW_TABLE

if TYPE_CHECKING:
    from uarm_tui.ui.models.session import TrainingSession


class TrainingLearners(Screen):
    """Picks the learner of the session, or the learners of a race."""

    ctx: DashboardContext
    session: "TrainingSession"

    def action_learner(self) -> None:
        """Pick a learner; a new one starts from an empty table (after asking about unsaved
        learning). One that reads another view of the scene (dqn on the default scene)
        opens a dashboard on that view, as ``uarm-tui --agent dqn`` does."""
        current = self.session.learner_name

        def chosen(name: str | None) -> None:
            if name is None or name == current:
                return
            from uarm_tui.learn.actors.actor import check_actors

            try:
                check_actors(name, self.session.learn)  # with actors: a learner they can play for
                scene = self.ctx.scene_for(name)
                if scene is not self.ctx.scene:
                    from uarm_tui.sim.factory import check_scene

                    check_scene(scene)
            except (UarmError, ValueError) as exc:
                self.notify(str(exc), title=f"cannot switch to {name}", severity="error", timeout=10)
                return

            def switch() -> None:
                self.session.pause()
                self.table_name = NEW_TABLE
                self._incoming_history = None
                if scene is not self.ctx.scene:
                    self._open_scene(dataclasses.replace(
                        self.ctx, scene=scene, learn=self.session.learn, seed=self.session.seed, agent=name, loaded=None, model=None,
                    ))
                    return
                self.session.replace(f"learner {name}: an empty table", RunState(self.session.learn, self.session.seed, name))

            self._after_confirm(f"The table has unsaved learning. Switch to {name} (an empty table)?", switch, "Switch anyway")

        learners = self.ctx.learners()
        views = {name: f"reads the {self.ctx.scene_for(name).observation} view" for name in learners if self.ctx.scene_for(name) is not self.ctx.scene}
        self.app.push_screen(LearnerPicker(current, learners, views), chosen)

    def action_race(self) -> None:
        from uarm_tui.ui.screens.preparing import PreparingScreen
        from uarm_tui.ui.screens.race import RaceScreen

        def chosen(names: list[str] | None) -> None:
            if not names:
                return
            config, seed = self.session.learn, self.session.seed

            def race(ctx: DashboardContext) -> RaceScreen:  # its own model, built by the preparing screen's worker
                return RaceScreen(self.ctx, config, seed, tuple(names), model=ctx.model)

            self.app.push_screen(PreparingScreen(dataclasses.replace(self.ctx, model=None), race, "cannot race"))

        self.session.pause()
        self._update_metrics()
        self.app.push_screen(RacePicker(learners_for(self.ctx.scene.features)), chosen)
