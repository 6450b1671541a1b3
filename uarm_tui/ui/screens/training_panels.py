"""The training screen's panels: what arrived is stored and marked stale; a timer redraws
the stale panels at most ``UI_HZ`` times a second (a part of :class:`~.training.TrainingScreen`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from textual import on
from textual.screen import Screen
from textual.widgets import Static

from uarm_tui.numbers import count, seconds
from uarm_tui.ui.messages import EpisodesFinished, FrameReady
from uarm_tui.ui.models.heatmap_model import ACTIONS, POSITIONS, HeatmapData
from uarm_tui.ui.models.session_measures import DISTANCE_EVERY
from uarm_tui.ui.widgets.chart import EpisodeChart
from uarm_tui.ui.widgets.heatmap import Heatmap, show_line
from uarm_tui.ui.widgets.metrics import MetricsPanel, MetricsState
from uarm_tui.ui.widgets.pickmap import PickMapView
from uarm_tui.ui.widgets.scene_view import SceneView
from uarm_tui.ui.widgets.strip import EpisodeStrip

if TYPE_CHECKING:
    from uarm_tui.ui.models.history import EpisodeHistory
    from uarm_tui.ui.models.live_frame import LiveFrame
    from uarm_tui.ui.models.rates import RateMeter
    from uarm_tui.ui.models.session import TrainingSession
    from uarm_tui.ui.screens.pages import Pages

UI_HZ = 10  # metrics and the scene, at most
HEAVY_EVERY = 3  # charts and heatmap every 3rd tick while training at full speed
CHART_WINDOW = 500  # episodes kept for the charts (bounded memory)
ROLLING = 100  # episodes in the rolling success rate
LOADING_HISTORY = "loading history..."  # while an opened table's episode CSV is read
PANELS = ("scene-panel", "metrics-panel", "heat-panel", "charts-panel")


class TrainingPanels(Screen):
    """Stores each frame and batch as it arrives and redraws the panels they make stale."""

    session: "TrainingSession"
    frame: "LiveFrame"
    history: "EpisodeHistory"
    rates: "RateMeter"
    pages: "Pages"
    view: str
    show_map: bool
    table_name: str
    note: str
    loading_history: bool
    _charts_dirty: bool
    _heat_dirty: bool
    _scene_dirty: bool
    _ticks: int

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

    @on(Heatmap.CursorMoved)
    def _cursor_moved(self, message: Heatmap.CursorMoved) -> None:
        self.query_one("#cursor", Static).update(message.heatmap.cursor_text())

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

    # --- which panels show ---------------------------------------------------------------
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
