"""The training screen's table files: save, reset, load (a table of another scene opens
with its scene), asking first about unsaved learning (a part of :class:`~.training.TrainingScreen`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from textual import on, work
from textual.screen import Screen

from uarm_tui.errors import UarmError
from uarm_tui.learn.run_state import RunState
from uarm_tui.ui.messages import LoadFailed, TableLoaded, TableSaved
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.past_episodes import read_history
from uarm_tui.ui.models.table_files import describe_table, list_tables
from uarm_tui.ui.screens.dialogs import CANCEL, SAVE, Choice, ConfirmDiscard, FilePicker
from uarm_tui.ui.screens.training_panels import CHART_WINDOW, ROLLING

if TYPE_CHECKING:
    from uarm_tui.ui.models.history import EpisodeHistory
    from uarm_tui.ui.models.session import TrainingSession

NEW_TABLE = "new"  # the table's name until it is saved


class TrainingTables(Screen):
    """Saves and opens tables through the session, which switches at a safe point."""

    ctx: DashboardContext
    session: "TrainingSession"
    table_name: str
    _incoming_history: "EpisodeHistory | None"
    _after_save: Callable[[], None] | None

    _update_metrics: Callable[[], None]  # TrainingPanels'

    @on(TableSaved)
    def _saved(self, message: TableSaved) -> None:
        self.table_name = message.path.name
        self.notify(f"{message.path.name} in {message.path.parent}/", title="table saved")  # the name first: it fits
        then, self._after_save = self._after_save, None
        if then is not None:
            then()
        self._update_metrics()

    def action_save(self) -> None:
        self.session.save(self.ctx.table_dir)

    def _after_confirm(self, question: str, then, discard_label: str = "Discard") -> None:
        """Run ``then()`` now, or after asking when the table has unsaved learning."""
        if not self.session.unsaved:
            then()
            return

        def answered(choice: str | None) -> None:
            if choice in (None, CANCEL):
                return
            if choice == SAVE:
                self._after_save = then  # only once the save succeeded
                self.action_save()
            else:
                then()

        self.app.push_screen(ConfirmDiscard(question, discard_label), answered)

    def action_reset(self) -> None:
        def reset() -> None:
            self.session.pause()
            self.table_name = NEW_TABLE
            self._incoming_history = None
            self.session.replace("reset to an empty table")

        self._after_confirm("The table has unsaved learning. Reset to an empty table?", reset, "Reset anyway")

    def action_load(self) -> None:
        self._after_confirm("The table has unsaved learning. Load another table?", self._pick_table, "Load anyway")

    def _pick_table(self) -> None:
        """The list is read now, after any "Save first", so the table just saved is in it.
        Every table is listed with its scene's name; one of another scene opens with
        its own scene (after asking)."""
        listed = {e.path: e for e in list_tables(self.ctx.table_dir, self.ctx.scene, self.ctx.config)}
        entries = [(e.path, e.about if e.same_scene or e.scene is None else f"{e.about} · opens with scene {e.scene_name}") for e in listed.values()]

        def chosen(path: Path | None) -> None:
            entry = listed.get(path) if path is not None else None
            if entry is None:
                return
            if entry.same_scene or entry.scene is None:  # an unreadable one: load says why
                self._load_table(entry.path)
                return
            question = (
                f"{entry.path.name} was made for scene {entry.scene_name}, not for this one ({self.ctx.scene_label}). "
                f"Open it with scene {entry.scene_name}? (The dashboard switches to that scene.)"
            )
            self.app.push_screen(
                Choice(question, f"Open with scene {entry.scene_name} (o)"),
                lambda yes: yes and self._load_table(entry.path, own_scene=True),
            )

        self.app.push_screen(
            FilePicker(f"Load a table from {self.ctx.table_dir}/", entries, f"no tables in {self.ctx.table_dir}/ yet (s saves one)"),
            chosen,
        )

    @work(thread=True, exclusive=True, group="load")
    def _load_table(self, path: Path, own_scene: bool = False) -> None:
        """Reading and validating a table takes a moment: off the event loop.
        ``own_scene``: it may be of another scene (it then opens with that scene)."""
        from uarm_tui.learn.storage import load_table

        try:
            loaded = load_table(path, None if own_scene else self.ctx.scene)
        except UarmError as exc:
            self.post_message(LoadFailed(str(exc)))
            return
        if loaded.scene.digest() != self.ctx.scene.digest():
            self.post_message(TableLoaded(loaded, None, ""))  # the new dashboard reads its history
            return
        history, about = read_history(loaded.path, loaded.progress["episodes"], CHART_WINDOW, ROLLING)
        self.post_message(TableLoaded(loaded, history, about))

    @on(LoadFailed)
    def _load_failed(self, message: LoadFailed) -> None:
        self.notify(message.text, title="cannot load", severity="error", timeout=8)

    @on(TableLoaded)
    def _table_loaded(self, message: TableLoaded) -> None:
        loaded, history, about = message.loaded, message.history, message.about
        self.session.pause()
        if loaded.scene.digest() != self.ctx.scene.digest():
            self._open_with_its_scene(loaded)
            return
        self.table_name = loaded.path.name
        self._incoming_history = history  # shown when the session reports the switch
        text = f"loaded {loaded.path} ({describe_table(loaded.manifest)})" + (f"; {about}" if about else "")
        self.session.replace(text, RunState.resume(loaded), source=loaded.path)

    def _open_with_its_scene(self, loaded) -> None:
        """A dashboard on the table's own scene, whose view the table fixes."""
        self._open_scene(dataclasses.replace(
            self.ctx, scene=loaded.scene, learn=loaded.learn, seed=loaded.seed, agent=loaded.agent,
            loaded=loaded, model=None, config=None, view_chosen=True,
        ))

    def _open_scene(self, ctx: DashboardContext) -> None:
        """A dashboard on ``ctx`` (another scene, or this one in another view), its model built first; this one closed."""
        from uarm_tui.ui.screens.preparing import PreparingScreen

        self.session.close()
        self.app.switch_screen(PreparingScreen(ctx, type(self)))  # a TrainingScreen
