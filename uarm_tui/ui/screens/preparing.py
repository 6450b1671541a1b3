"""The first screen while a scene's model is built: a wide scene checks that each of
its layouts can succeed (``scenes/wide-transfer.toml``: ~3 s), which must not
leave the terminal blank. Built in a worker, then the training screen replaces it."""

from __future__ import annotations

import dataclasses

from textual import events, on, work
from textual.app import ComposeResult
from textual.screen import Screen
from textual.widgets import Static

from uarm_tui.ui.messages import ScenePrepared
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.screens.sizing import adapt


class PreparingScreen(Screen):
    def __init__(self, ctx: DashboardContext, then=None) -> None:
        """``then(ctx)``: the screen to show once the model is built (default: training)."""
        super().__init__()
        self.ctx = ctx
        self.then = then

    def compose(self) -> ComposeResult:
        yield Static(f"uarm-tui · preparing scene {self.ctx.scene_label} (its layouts and moves)...", id="title")
        yield Static(f"preparing scene {self.ctx.scene_label}...", id="preparing")

    def on_mount(self) -> None:
        self._prepare()

    @on(events.Resize)
    def _resized(self, event: events.Resize) -> None:
        adapt(self, event.size)

    @work(thread=True, group="prepare", exit_on_error=True)
    def _prepare(self) -> None:
        from uarm_tui.sim.env import PickPlaceEnv

        model = PickPlaceEnv(self.ctx.scene).model
        self.post_message(ScenePrepared(dataclasses.replace(self.ctx, model=model)))

    @on(ScenePrepared)
    def _prepared(self, message: ScenePrepared) -> None:
        from uarm_tui.ui.screens.training import TrainingScreen

        then = self.then or TrainingScreen
        self.app.switch_screen(then(message.ctx))
