"""The training screen: controls, live metrics and charts, the scene, the Q-table heatmap.

Its parts: ``training_panels`` (hands frames to the panels of ``widgets/live_panels``), ``training_tables``, ``training_learners``, ``training_qstar`` (docs/dashboard.md).
"""

from __future__ import annotations

from pathlib import Path

from textual import events, on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Grid
from textual.widgets import Footer, Static
from textual.worker import Worker, WorkerState

from uarm_tui.learn.run_state import RunState
from uarm_tui.sim.factory import PickPlaceEnv
from uarm_tui.ui.messages import HistoryRead, ScreenPublisher, SessionFailed, TableReplaced, TrainingStopped
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.history import EpisodeHistory
from uarm_tui.ui.models.live_frame import LiveFrame, ready_frame
from uarm_tui.ui.models.pace import next_pace
from uarm_tui.ui.models.past_episodes import read_history
from uarm_tui.ui.models.rates import RateMeter
from uarm_tui.ui.models.session import TrainingSession
from uarm_tui.ui.screens.dialogs import HELP
from uarm_tui.ui.screens.pages import Page, Pages
from uarm_tui.ui.screens.sizing import adapt
from uarm_tui.ui.screens.training_learners import TrainingLearners
from uarm_tui.ui.screens.training_panels import CHART_WINDOW, ROLLING, UI_HZ, TrainingPanels
from uarm_tui.ui.screens.training_qstar import TrainingQStar
from uarm_tui.ui.screens.training_tables import NEW_TABLE, TrainingTables
from uarm_tui.ui.widgets.heatmap import Heatmap
from uarm_tui.ui.widgets.keybar import KeyBar
from uarm_tui.ui.widgets.live_panels import ChartsPanel

SCENE_ROWS = 16  # the scene row at least: a drawing, its status and its legend
# small terminals: one page of panels at a time (tab turns the page)
TRAINING_PAGES = (
    Page("scene", "scene & learning", ("scene-panel", "metrics-panel")),
    Page("heat", "Q-table", ("heat-panel",)),
    Page("charts", "charts", ("charts-panel",)),
)
PANEL_TITLES = {"scene-panel": "Scene (2D plus height)", "metrics-panel": "Learning", "charts-panel": f"Last {CHART_WINDOW} episodes"}


class TrainingScreen(TrainingPanels, TrainingTables, TrainingLearners, TrainingQStar):
    """Training, driven by keys; its workers report by messages, handled by ``@on``."""

    BINDINGS = [
        Binding("space", "toggle", "run", tooltip="start or pause training"),
        Binding("e", "episode", "episode", tooltip="run one episode"),
        Binding("a", "action", "step", tooltip="run one action of the current episode"),
        Binding("m", "animate", "animate", tooltip="switch between full speed and animated moves"),
        Binding("v", "view", "view", tooltip="heatmap: Q of each action here / best Q at each position"),
        Binding("f", "pickmap", "map", tooltip="pick-from map: the greedy policy from every layout (a continuous scene: a density of drawn episodes) / back to the Q-table"),
        Binding("n", "learner", "learner", tooltip="choose the learner (starts an empty table)"),
        Binding("c", "race", "race", tooltip="race 2 to 4 learners side by side on this scene and seed"),
        Binding("tab", "page", "panels", show=False, tooltip="small terminals: show the next panels (one page at a time)"),
        Binding("z", "zoom", "zoom", tooltip="zoom a panel to the whole screen (again: the next one, then back)"),
        Binding("s", "save", "save", tooltip="save the table to saved_tables/ under a new name"),
        Binding("l", "load", "load", tooltip="load a table from saved_tables/"),
        Binding("r", "reset", "reset", tooltip="start again from an empty table"),
        Binding("o", "replays", "replay", tooltip="open a replay from replays/"),
        Binding("p", "play", "play", tooltip="play one episode yourself: you choose every action"),
        Binding("minus", "pace(1)", "pace", key_display="-/+", tooltip="animated mode: slower moves (- slower, + faster)"),
        Binding("plus,equals_sign", "pace(-1)", "faster", show=False, tooltip="animated mode: faster moves"),
        Binding("q", "quit", "quit", tooltip="quit (asks first if the table has unsaved learning)"),
        HELP,
    ]

    def __init__(self, ctx: DashboardContext) -> None:
        super().__init__()
        self.ctx = ctx
        self.env = PickPlaceEnv(ctx.scene, model=ctx.model)
        loaded = ctx.loaded
        self.session = TrainingSession(
            self.env,
            RunState.resume(loaded, ctx.learn, ctx.seed, ctx.agent) if loaded else RunState(ctx.learn, ctx.seed, ctx.agent),
            source=loaded.path if loaded else None,
            measure_qstar=ctx.measure_qstar,
        )
        self.history = EpisodeHistory(CHART_WINDOW, ROLLING)
        self.rates = RateMeter()
        # built here, before the worker starts (later frames come from the worker)
        self.frame: LiveFrame = self.session.between_frame(ready_frame(self.env, "ready"))
        self.table_name = loaded.path.name if loaded else NEW_TABLE
        self._incoming_history: EpisodeHistory | None = None  # a loaded table's, shown once the switch is done
        self._replacements = 0  # table switches so far: a history read for an older table is dropped
        self.note = ""
        self.quitting = False
        self._after_save = None  # what "save first" continues with, once the save succeeded
        self.worker: Worker | None = None
        self.pages = Pages(self, TRAINING_PAGES, PANEL_TITLES)
        self.start_running = False  # a space pressed while the scene was prepared: run once mounted

    # --- layout ------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield Static(self._title(), id="title")
        with Grid(id="training"):
            yield from self.build_panels(self.ctx.scene, distance_title(self.env), {**PANEL_TITLES, "heat-panel": "Q-table"})
        yield KeyBar(type(self).BINDINGS, id="keybar")
        yield Footer()

    def _title(self) -> str:
        c = self.ctx
        actors = f" · {self.session.learn.actors} actors" if self.session.learn.actors > 1 else ""
        return f"uarm-tui · training · scene {c.scene_label} · seed {self.session.seed} · {self.session.learner_name}{actors}"

    def on_mount(self) -> None:
        getattr(self.app, "sessions", []).append(self.session)
        self.query_one(Heatmap).focus()
        self.worker = self._train()
        if self.start_running:
            self.session.start()
        self.set_interval(1 / UI_HZ, self._redraw)
        self._update_metrics()
        self._update_heatmap()
        if self.ctx.loaded is not None and self.ctx.loaded.progress["episodes"]:
            self.panel(ChartsPanel).set_reading(True)  # drawn first; the charts fill in once the CSV is read
            self._read_history(self.ctx.loaded.path, self.ctx.loaded.progress["episodes"], 0)
        self._watch_qstar()

    @on(events.Resize)
    def _resized(self, event: events.Resize) -> None:
        adapt(self, event.size)
        # the scene's row: its drawing at 120x40 (16 lines), more on taller terminals
        layout_line = len(self.env.layouts) > 1  # the status names the episode's layout
        top = max(SCENE_ROWS + layout_line, (event.size.height - 3) * 2 // 5)
        self.query_one("#training").styles.grid_rows = "1fr" if self.pages.compact else f"{top} 1fr"
        self.pages.resized(event.size)

    # --- workers -------------------------------------------------------------------------
    @work(thread=True, name="training", exit_on_error=True)
    def _train(self) -> None:
        """The training session's loop, until it is closed; it reports by messages."""
        self.session.run(ScreenPublisher(self))

    # --- messages from the training worker -----------------------------------------------

    @on(SessionFailed)
    def _failed(self, message: SessionFailed) -> None:
        text = message.text
        if self._after_save is not None:
            self._after_save = None
            text += " (so nothing else was done: the learning is still here, unsaved)"
        self.notify(text, title="error", severity="error", timeout=10)
        self._update_metrics()

    @on(TrainingStopped)
    def _stopped(self, message: TrainingStopped) -> None:
        self.note = message.text
        self.notify(message.text, title="training paused")
        self._update_metrics()

    @on(TableReplaced)
    def _replaced(self, message: TableReplaced) -> None:
        self._replacements += 1
        self.history = self._incoming_history or EpisodeHistory(CHART_WINDOW, ROLLING)
        self._incoming_history = None
        self.rates.reset()
        self.note = ""
        self.notify(message.text)
        self.query_one("#title", Static).update(self._title())
        self._update_metrics()
        self._watch_qstar()  # a loaded table may bring another discount: its own Q*

    @on(Worker.StateChanged)
    def _worker_changed(self, event: Worker.StateChanged) -> None:
        if event.worker is self.worker and event.state in (WorkerState.SUCCESS, WorkerState.ERROR, WorkerState.CANCELLED):
            if self.quitting:
                self.app.exit()

    # --- actions -------------------------------------------------------------------------
    def action_toggle(self) -> None:
        if self.session.toggle():
            self.note = ""
            self.rates.reset()
        self._update_metrics()

    def action_episode(self) -> None:
        self.session.step_episode()

    def action_action(self) -> None:
        if self._refuse_watching("single actions"):
            return
        self.session.step_action()

    def action_animate(self) -> None:
        if self._refuse_watching("animated mode"):
            return
        self.session.set_animated(not self.session.animated)
        self._update_metrics()

    def _refuse_watching(self, what: str) -> bool:
        """With parallel actors the moves happen in their processes: say so, instead of watching."""
        if self.session.watchable:
            return False
        n = self.session.learn.actors
        where = (f"the {n} actor-learners play the episodes, all but one's in their own processes"
                 if self.session.learn.actor_mode == "hogwild" else f"the {n} actors play the episodes in their own processes")
        self.notify(
            f"{what}: {where}, so there are no moves to watch here; e runs one episode "
            "(open the dashboard with --actors 1 to watch)",
            severity="warning", timeout=8,
        )
        return True

    def action_pace(self, direction: int) -> None:
        self.session.set_pace(next_pace(self.session.pace, direction))
        self._update_metrics()

    @work(thread=True, group="history")
    def _read_history(self, path: Path, episodes: int, replacements: int) -> None:
        """The table the dashboard opened on: its charts, read off the event loop
        (a 100,000-row CSV takes seconds: the screen is drawn and answers keys meanwhile)."""
        history, about = read_history(path, episodes, CHART_WINDOW, ROLLING)
        self.post_message(HistoryRead(history, about, replacements))

    @on(HistoryRead)
    def _history_read(self, message: HistoryRead) -> None:
        self.panel(ChartsPanel).set_reading(False)
        if message.table_switches != self._replacements or self.history.count:
            self._redraw(force=True)
            return  # another table meanwhile, or training already went on: that one's charts stay
        self.history = message.history
        self._redraw(force=True)
        if message.about:
            self.notify(message.about)

    def action_replays(self) -> None:
        from uarm_tui.ui.screens.replay import open_replay_picker

        self.session.pause()
        self._update_metrics()
        open_replay_picker(self.app, self.ctx.replay_dir)

    def action_play(self) -> None:
        from uarm_tui.ui.screens.play import play_screen

        self.session.pause()
        self._update_metrics()
        s = self.session
        self.app.push_screen(play_screen(self.ctx.scene, s.learn, s.seed, s.learner_name, self.ctx.replay_dir, self.frame.progress.episodes, s, self.ctx.scene_label))

    def action_quit(self) -> None:
        def leave() -> None:
            self.quitting = True
            self.session.close()
            if self.worker is None or self.worker.is_finished:
                self.app.exit()

        self._after_confirm("The table has unsaved learning. Quit anyway?", leave, "Quit without saving")

    def on_unmount(self) -> None:
        self.session.close()



def distance_title(env) -> str:
    """The distance chart's title; with several layouts, Q* is that of the first one's start."""
    if len(env.layouts) < 2:
        return "distance to Q*"
    return "distance to Q* (check layout 0)" if env.scene.layout.uniform else "distance to Q* (layout 0)"

