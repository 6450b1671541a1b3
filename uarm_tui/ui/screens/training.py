"""The training screen: controls, live metrics and charts, the scene, the Q-table heatmap.

Training runs in a thread worker (:class:`~uarm_tui.ui.models.session.TrainingSession`)
that posts messages here; so do the other workers (loading a table, reading its
history, Q*): every one is ``@work`` and reports with a message of
``uarm_tui.ui.messages``, handled by ``@on``. Handlers only store what arrived; a
timer redraws the charts, metrics and heatmap at most ``UI_HZ`` times a second,
so however fast episodes finish, the event loop stays free for keys.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual import events
from textual.containers import Grid
from textual.screen import Screen
from textual.widgets import Footer, Static
from textual.worker import Worker, WorkerState

from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import learners_for
from uarm_tui.learn.run_state import RunState
from uarm_tui.sim.factory import PickPlaceEnv
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.heatmap_model import ACTIONS, POSITIONS, HeatmapData
from uarm_tui.ui.models.history import EpisodeHistory
from uarm_tui.ui.messages import (
    DistanceMeasured, EpisodesFinished, FrameReady, HistoryRead, LoadFailed, QStarReady, ScreenPublisher,
    SessionFailed, TableLoaded, TableReplaced, TableSaved, TrainingStopped,
)
from uarm_tui.numbers import count, seconds
from uarm_tui.ui.models.pace import next_pace
from uarm_tui.ui.models.past_episodes import read_history
from uarm_tui.ui.models.rates import RateMeter
from uarm_tui.ui.screens.dialogs import CANCEL, HELP, SAVE, Choice, ConfirmDiscard, FilePicker, LearnerPicker, RacePicker
from uarm_tui.ui.screens.pages import Page, Pages
from uarm_tui.ui.screens.sizing import adapt
from uarm_tui.ui.models.session import DISTANCE_EVERY, LiveFrame, TrainingSession
from uarm_tui.ui.models.table_files import describe_table, list_tables
from uarm_tui.ui.widgets.chart import EpisodeChart
from uarm_tui.ui.widgets.heatmap import Heatmap, show_line
from uarm_tui.ui.widgets.keybar import KeyBar
from uarm_tui.ui.widgets.metrics import MetricsPanel, MetricsState
from uarm_tui.ui.widgets.panel import Panel
from uarm_tui.ui.widgets.pickmap import PickMapView
from uarm_tui.ui.widgets.scene_view import SceneView
from uarm_tui.ui.widgets.strip import EpisodeStrip

UI_HZ = 10  # metrics and the scene, at most
PANELS = ("scene-panel", "metrics-panel", "heat-panel", "charts-panel")
HEAVY_EVERY = 3  # charts and heatmap every 3rd tick while training at full speed
CHART_WINDOW = 500  # episodes kept for the charts (bounded memory)
ROLLING = 100  # episodes in the rolling success rate
NEW_TABLE = "new"  # the table's name until it is saved
LOADING_HISTORY = "loading history..."  # while an opened table's episode CSV is read
SCENE_ROWS = 16  # the scene row at least: a drawing, its status and its legend
# small terminals: one page of panels at a time (tab turns the page)
TRAINING_PAGES = (
    Page("scene", "scene & learning", ("scene-panel", "metrics-panel")),
    Page("heat", "Q-table", ("heat-panel",)),
    Page("charts", "charts", ("charts-panel",)),
)
PANEL_TITLES = {"scene-panel": "Scene (2D plus height)", "metrics-panel": "Learning", "charts-panel": f"Last {CHART_WINDOW} episodes"}


class TrainingScreen(Screen):
    BINDINGS = [
        Binding("space", "toggle", "run", tooltip="start or pause training"),
        Binding("e", "episode", "episode", tooltip="run one episode"),
        Binding("a", "action", "step", tooltip="run one action of the current episode"),
        Binding("m", "animate", "animate", tooltip="switch between full speed and animated moves"),
        Binding("v", "view", "view", tooltip="heatmap: Q of each action here / best Q at each position"),
        Binding("f", "pickmap", "map", tooltip="pick-from map: the greedy policy from every layout / back to the Q-table"),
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
        self.frame: LiveFrame = self.session.between_frame(self.session.ready_frame("ready"))
        self.view = ACTIONS
        self.show_map = False  # the heat panel shows the pick-from map instead of the heatmap
        self.table_name = loaded.path.name if loaded else NEW_TABLE
        self._incoming_history: EpisodeHistory | None = None  # a loaded table's, shown once the switch is done
        self._replacements = 0  # table switches so far: a history read for an older table is dropped
        self.note = ""
        self.quitting = False
        self._charts_dirty = True
        self._heat_dirty = True
        self._scene_dirty = False
        self._ticks = 0
        self._after_save = None  # what "save first" continues with, once the save succeeded
        self.loading_history = False  # the opened table's CSV is being read
        self.worker: Worker | None = None
        self.pages = Pages(self, TRAINING_PAGES, PANEL_TITLES)
        self.start_running = False  # a space pressed while the scene was prepared: run once mounted

    # --- layout ------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield Static(self._title(), id="title")
        with Grid(id="training"):
            with Panel(id="scene-panel", classes="panel", title="Scene (2D plus height)"):
                yield SceneView(self.ctx.scene, self.frame.scene, id="scene")
            with Panel(id="metrics-panel", classes="panel", title="Learning"):
                yield MetricsPanel(id="metrics")
                yield EpisodeStrip(id="strip")
            with Panel(id="heat-panel", classes="panel", title="Q-table"):
                yield Heatmap(id="heatmap", titled=False)
                yield Static("cursor: -", id="cursor")
                yield PickMapView(self.ctx.scene, id="pickmap")
            with Panel(id="charts-panel", classes="panel", title=f"Last {CHART_WINDOW} episodes"):
                yield EpisodeChart("reward per episode", id="reward-chart")
                yield EpisodeChart("actions per episode", lo=0, id="actions-chart")
                yield EpisodeChart(f"success rate (last {ROLLING})", lo=0, hi=1, id="success-chart")
                yield EpisodeChart(distance_title(self.env), lo=0, id="distance-chart")
        yield KeyBar(type(self).BINDINGS, id="keybar")
        yield Footer()

    def _title(self) -> str:
        c = self.ctx
        actors = f" · {self.session.learn.actors} actors" if self.session.learn.actors > 1 else ""
        return f"uarm-tui · training · scene {c.scene_label} · seed {self.session.seed} · {self.session.agent_name}{actors}"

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
            self.loading_history = True  # drawn first; the charts fill in once the CSV is read
            self.query_one("#charts-panel", Panel).border_subtitle = LOADING_HISTORY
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

    def _watch_qstar(self) -> None:
        """Chart the distance to Q* as soon as it is known (now, if it is already)."""
        watch = self.session.qstar
        if watch is None:
            return
        if watch.ready:
            self._qstar_ready()
        elif watch.attempted:
            self._compute_qstar(watch)

    @work(thread=True, group="qstar")
    def _compute_qstar(self, watch) -> None:
        watch.compute()
        self.post_message(QStarReady())

    @on(QStarReady)
    def _qstar_ready(self, message: QStarReady | None = None) -> None:
        """Measure at once, so a paused run (or one that stopped meanwhile) charts it too."""
        self.session.measure_distance(lambda distances: self.post_message(DistanceMeasured(distances)))
        self._charts_dirty = True

    @on(DistanceMeasured)
    def _distance_measured(self, message: DistanceMeasured) -> None:
        if len(message.distances) > len(self.frame.distances) or not self.frame.distances:
            self.frame = dataclasses.replace(self.frame, distances=message.distances, qstar_note=self.session.qstar_note())
        self._charts_dirty = True
        self._redraw(force=True)

    # --- messages from the training worker -----------------------------------------------
    @on(EpisodesFinished)
    def _episodes_finished(self, message: EpisodesFinished) -> None:
        self.history.extend(message.batch)
        self.rates.add(self.history.count, self.history.steps)
        self._charts_dirty = True
        self._heat_dirty = True

    @on(FrameReady)
    def _frame_ready(self, message: FrameReady) -> None:
        self.frame = message.frame
        self._heat_dirty = True
        if self._full_speed():
            self._scene_dirty = True  # drawn by the next tick
        else:
            self.query_one(SceneView).show(message.frame.scene)  # animation and steps: at once
            if message.frame.in_episode or not self.session.running:
                self._redraw(force=True)

    @on(TableSaved)
    def _saved(self, message: TableSaved) -> None:
        self.table_name = message.path.name
        self.notify(f"{message.path.name} in {message.path.parent}/", title="table saved")  # the name first: it fits
        then, self._after_save = self._after_save, None
        if then is not None:
            then()
        self._update_metrics()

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
        self._charts_dirty = True
        self._update_metrics()
        self._watch_qstar()  # a loaded table may bring another discount: its own Q*

    @on(Worker.StateChanged)
    def _worker_changed(self, event: Worker.StateChanged) -> None:
        if event.worker is self.worker and event.state in (WorkerState.SUCCESS, WorkerState.ERROR, WorkerState.CANCELLED):
            if self.quitting:
                self.app.exit()

    @on(Heatmap.CursorMoved)
    def _cursor_moved(self, message: Heatmap.CursorMoved) -> None:
        self.query_one("#cursor", Static).update(message.heatmap.cursor_text())

    # --- drawing -------------------------------------------------------------------------
    def _full_speed(self) -> bool:
        return self.session.running and not self.session.animated

    def _redraw(self, force: bool = False) -> None:
        """Redraw what changed; while training at full speed, the costly panels only
        every ``HEAVY_EVERY`` ticks, which leaves the worker most of the CPU."""
        self._ticks += 1
        heavy = force or not self._full_speed() or self._ticks % HEAVY_EVERY == 0
        if self._scene_dirty and self.frame is not None:
            self._scene_dirty = False
            self.query_one(SceneView).show(self.frame.scene)
        if self._charts_dirty and heavy:
            self._charts_dirty = False
            h = self.history
            empty = f"({LOADING_HISTORY})" if self.loading_history else None
            self.query_one("#reward-chart", EpisodeChart).show(h.episodes, h.rewards, empty)
            self.query_one("#actions-chart", EpisodeChart).show(h.episodes, h.actions, empty)
            self.query_one("#success-chart", EpisodeChart).show(h.episodes, h.success_rate, empty)
            self._update_distance()
            self.query_one(EpisodeStrip).show(h.outcomes)
            self._update_metrics()
        elif self.session.running or force:  # forced: a new frame's counts, even with the charts drawn already
            self._update_metrics()
        if self._heat_dirty and heavy:
            self._heat_dirty = False
            self._update_heatmap()

    def _update_metrics(self) -> None:
        s = self.session
        p = self.frame.progress
        running = s.running
        mode = "running" if running else "paused"
        pace = f"animated, {seconds(s.pace)} per move" if s.animated else "full speed"
        self.query_one(MetricsPanel).show(
            MetricsState(
                progress=p,
                epsilon=s.learn.epsilon_for(p.episodes + 1),
                max_episodes=s.learn.max_episodes,
                table_rows=self.frame.table_rows,
                mode=mode,
                pace=pace,
                rates=self.rates.rates() if running else None,
                table_name=self.table_name,
                unsaved=s.unsaved,
                stop_note=self.note,
                actors=self.frame.actors,
            ),
            self.history,
        )

    def _update_distance(self) -> None:
        f = self.frame
        first = self.history.episodes[0] if self.history.count else 0
        shown = [(k, d) for k, d in f.distances if k >= first]  # the charts' window
        empty = f.qstar_note or f"(Q* is ready: measured now, then every {DISTANCE_EVERY} episodes)"
        if len(shown) == 1:  # a chart of one point reads as nothing: say what it is
            (k, d), = shown
            empty = f"{d:.2f} at ep {count(k)}, the one measurement so far (Q* was ready then; then every {DISTANCE_EVERY} episodes of training)"
            shown = []
        self.query_one("#distance-chart", EpisodeChart).show([k for k, _ in shown], [d for _, d in shown], empty)

    def heatmap_data(self) -> HeatmapData:
        """What the heatmap shows now (tests read it too): the view chosen, of the
        newest frame's table snapshot."""
        return self.frame.heat.of(self.view)

    def _update_heatmap(self) -> None:
        if self.show_map:
            self.pages.title("heat-panel", "Pick-from map")
            self.query_one(PickMapView).show(self.frame.picks)
            return
        heat = self.query_one(Heatmap)
        data = self.heatmap_data()
        self.pages.title("heat-panel", data.title)
        heat.show(data)
        show_line(self.query_one("#cursor", Static), heat.cursor_text())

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

    def action_zoom(self) -> None:
        """Maximise the panels in turn, then back to all four."""
        current = self.maximized.id if self.maximized is not None else None
        nxt = PANELS[0] if current not in PANELS else (PANELS[PANELS.index(current) + 1] if current != PANELS[-1] else None)
        if nxt is None:
            self.minimize()
        else:
            self.pages.show_panel(nxt)
            self.maximize(self.query_one(f"#{nxt}"), container=False)
        self._redraw(force=True)

    def action_view(self) -> None:
        self.view = POSITIONS if self.view == ACTIONS else ACTIONS
        self.pages.show("heat")
        self._update_heatmap()

    def action_page(self) -> None:
        self.pages.turn()

    def action_pickmap(self) -> None:
        """The heat panel: the Q-table heatmap, or the pick-from map."""
        self.show_map = not self.show_map
        self.query_one(Heatmap).display = not self.show_map
        self.query_one("#cursor").display = not self.show_map
        self.query_one(PickMapView).display = self.show_map
        self.pages.show("heat")
        self._update_heatmap()

    def action_learner(self) -> None:
        """Pick a learner; a new one starts from an empty table (after asking about unsaved
        learning). One that reads another view of the scene (dqn on the default scene)
        opens a dashboard on that view, as ``uarm-tui --agent dqn`` does."""
        current = self.session.agent_name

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
        self.app.switch_screen(PreparingScreen(ctx, TrainingScreen))

    @work(thread=True, group="history")
    def _read_history(self, path: Path, episodes: int, replacements: int) -> None:
        """The table the dashboard opened on: its charts, read off the event loop
        (a 100,000-row CSV takes seconds: the screen is drawn and answers keys meanwhile)."""
        history, about = read_history(path, episodes, CHART_WINDOW, ROLLING)
        self.post_message(HistoryRead(history, about, replacements))

    @on(HistoryRead)
    def _history_read(self, message: HistoryRead) -> None:
        self.loading_history = False
        self.query_one("#charts-panel", Panel).border_subtitle = ""
        self._charts_dirty = True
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
        self.app.push_screen(play_screen(self.ctx.scene, s.learn, s.seed, s.agent_name, self.ctx.replay_dir, self.frame.progress.episodes, s, self.ctx.scene_label))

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
    return "distance to Q*" if len(env.layouts) < 2 else "distance to Q* (layout 0)"

