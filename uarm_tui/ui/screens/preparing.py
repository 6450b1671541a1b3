"""The first screen while a scene's model is built: a wide scene checks that each of
its layouts can succeed (``scenes/wide-transfer.toml``: ~3 s), which must not
leave the terminal blank; so must importing torch for ``dqn`` (seconds, cold). Built
in a worker, then the screen asked for (training, the race) replaces it. A ``space``
pressed meanwhile is kept: that screen starts running at once."""

from __future__ import annotations

import dataclasses
from typing import Callable

from textual import events, on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.screen import Screen
from textual.widgets import Static

from uarm_tui.errors import UarmError
from uarm_tui.ui.messages import ScenePrepared
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.screens.sizing import adapt


class PreparingScreen(Screen):
    BINDINGS = [Binding("space", "start", "run when ready", tooltip="start as soon as the scene is ready")]

    def __init__(self, ctx: DashboardContext, then: Callable[[DashboardContext], Screen], refused: str | None = None) -> None:
        """``then(ctx)``: the screen to show once the model is built (``ctx.model``).
        With ``refused``, a UarmError it raises (a learner refusing its settings, say)
        is a notification of that title and the screen below comes back."""
        super().__init__()
        self.ctx = ctx
        self.then = then
        self.refused = refused
        self.start_when_ready = False

    def compose(self) -> ComposeResult:
        torch = f", and torch for {self.ctx.agent}" if _needs_torch(self.ctx.agent) else ""
        yield Static(f"uarm-tui · preparing scene {self.ctx.scene_label}: its layouts and moves{torch}...", id="title")
        yield Static(self._text(), id="preparing")

    def _text(self) -> str:
        then = "it starts as soon as it is ready" if self.start_when_ready else "space: start as soon as it is ready"
        return f"preparing scene {self.ctx.scene_label}...\n{then}"

    def action_start(self) -> None:
        self.start_when_ready = True
        self.query_one("#preparing", Static).update(self._text())

    def on_mount(self) -> None:
        self._prepare()

    @on(events.Resize)
    def _resized(self, event: events.Resize) -> None:
        adapt(self, event.size)

    @work(thread=True, group="prepare", exit_on_error=True)
    def _prepare(self) -> None:
        from uarm_tui.sim.factory import scene_model

        model = scene_model(self.ctx.scene)
        if _needs_torch(self.ctx.agent):  # its network's library: imported here, not on the event loop
            from uarm_tui.learn.function_values import require_torch

            require_torch()
        self.post_message(ScenePrepared(dataclasses.replace(self.ctx, model=model)))

    @on(ScenePrepared)
    def _prepared(self, message: ScenePrepared) -> None:
        try:
            screen = self.then(message.ctx)
        except UarmError as exc:
            if self.refused is None:
                raise
            self.app.notify(str(exc), title=self.refused, severity="error", timeout=8)
            self.app.pop_screen()
            return
        screen.start_running = self.start_when_ready  # a space pressed here: it runs once mounted
        self.app.switch_screen(screen)


def _needs_torch(agent: str) -> bool:
    """Does the registry say ``agent``'s values are a torch network?"""
    from uarm_tui.learn.agents import learner_entry

    return learner_entry(agent).needs_torch
