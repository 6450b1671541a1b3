"""The first screen while a scene's model is built: a wide scene checks that each of
its layouts can succeed (``scenes/wide-transfer.toml``: ~3 s), which must not
leave the terminal blank. Built in a worker, then the screen asked for (training, the race) replaces it."""

from __future__ import annotations

import dataclasses
from typing import Callable

from textual import events, on, work
from textual.app import ComposeResult
from textual.screen import Screen
from textual.widgets import Static

from uarm_tui.errors import UarmError
from uarm_tui.ui.messages import ScenePrepared
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.screens.sizing import adapt


class PreparingScreen(Screen):
    def __init__(self, ctx: DashboardContext, then: Callable[[DashboardContext], Screen], refused: str | None = None) -> None:
        """``then(ctx)``: the screen to show once the model is built (``ctx.model``).
        With ``refused``, a UarmError it raises (a learner refusing its settings, say)
        is a notification of that title and the screen below comes back."""
        super().__init__()
        self.ctx = ctx
        self.then = then
        self.refused = refused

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
        from uarm_tui.sim.factory import scene_model

        model = scene_model(self.ctx.scene)
        self.post_message(ScenePrepared(dataclasses.replace(self.ctx, model=model)))

    @on(ScenePrepared)
    def _prepared(self, message: ScenePrepared) -> None:
        if self.refused is None:
            self.app.switch_screen(self.then(message.ctx))
            return
        try:
            screen = self.then(message.ctx)
        except UarmError as exc:
            self.app.notify(str(exc), title=self.refused, severity="error", timeout=8)
            self.app.pop_screen()
            return
        self.app.switch_screen(screen)
