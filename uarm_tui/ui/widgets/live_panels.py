"""The training screen's four panels, each drawn from the frame and the episodes it is
handed: the scene, the learning numbers with the strip, the heat panel, the charts."""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

from textual import on
from textual.app import ComposeResult
from textual.widgets import Static

from uarm_tui.numbers import count, seconds
from uarm_tui.ui.models.heatmap_model import ACTIONS, HeatmapData
from uarm_tui.ui.models.session_measures import DISTANCE_EVERY
from uarm_tui.ui.widgets.chart import EpisodeChart
from uarm_tui.ui.widgets.heatmap import Heatmap, show_line
from uarm_tui.ui.widgets.live_panel import LivePanel, Pace, full_speed
from uarm_tui.ui.widgets.metrics import MetricsPanel, MetricsState
from uarm_tui.ui.widgets.pickmap import PickMapView
from uarm_tui.ui.widgets.scene_view import SceneView
from uarm_tui.ui.widgets.strip import EpisodeStrip

if TYPE_CHECKING:
    from uarm_tui.sim.config import SceneConfig
    from uarm_tui.ui.models.history import EpisodeHistory
    from uarm_tui.ui.models.live_frame import LiveFrame
    from uarm_tui.ui.models.rates import RateMeter
    from uarm_tui.ui.models.session import TrainingSession

CHART_WINDOW = 500  # episodes kept for the charts (bounded memory)
ROLLING = 100  # episodes in the rolling success rate
LOADING_HISTORY = "loading history..."  # while an opened table's episode CSV is read


class ScenePanel(LivePanel):
    """The scene; at full speed the newest at the next tick, else every frame at once (the animation)."""

    READS_EPISODES = False

    def __init__(self, scene: "SceneConfig", pace: Pace, frame: "LiveFrame", **kwargs) -> None:
        super().__init__(pace, frame, **kwargs)
        self.scene = scene

    def compose(self) -> ComposeResult:
        yield SceneView(self.scene, self.frame.scene, id="scene")

    def reads_changed(self, before: "LiveFrame", frame: "LiveFrame") -> bool:
        return frame.scene is not before.scene

    def draws_at_once(self, frame: "LiveFrame") -> bool:
        return not full_speed(self.pace)

    def draw(self) -> None:
        self.query_one(SceneView).show(self.frame.scene)


class LearningPanel(LivePanel):
    """The numbers, redrawn on every tick they changed (every tick while training runs: the
    speed ages), and the strip of recent episodes, at the heavy panels' rate."""

    def __init__(self, session: "TrainingSession", rates: "RateMeter", labels: Callable[[], tuple[str, str]], frame: "LiveFrame", history: "EpisodeHistory", **kwargs) -> None:
        """``labels``: the table's name and the stop note, which the screen keeps."""
        super().__init__(session, frame, history, **kwargs)
        self.session, self.rates, self.labels = session, rates, labels
        self.strip_stale = True

    def compose(self) -> ComposeResult:
        yield MetricsPanel(id="metrics")
        yield EpisodeStrip(id="strip")

    def take_history(self, history: "EpisodeHistory") -> None:
        super().take_history(history)
        self.strip_stale = True

    def refresh_if_stale(self, force: bool = False) -> None:
        self._ticks += 1
        if self.strip_stale and (force or self.due(heavy=True)):
            self.strip_stale = False
            self.query_one(EpisodeStrip).show(self.history.outcomes)
        if self.stale or self.session.running:
            self.stale = False
            self.draw()

    def draw(self) -> None:
        """The numbers now (also called by the screen's keys that change them)."""
        s, p = self.session, self.frame.progress
        table_name, note = self.labels()
        self.query_one(MetricsPanel).show(
            MetricsState(
                progress=p,
                epsilon=s.learn.epsilon_for(p.episodes + 1),
                max_episodes=s.learn.max_episodes,
                table_rows=self.frame.table_rows,
                mode="running" if s.running else "paused",
                pace=f"animated, {seconds(s.pace)} per move" if s.animated else "full speed",
                rates=self.rates.rates() if s.running else None,
                table_name=table_name,
                unsaved=s.unsaved,
                stop_note=note,
                actors=self.frame.actors,
                rows_noun="view" if s.env.scene.continuous else "state",
            ),
            self.history,
        )


class HeatPanel(LivePanel):
    """The values' heatmap (``view``: actions or positions) with its cursor line, or the
    pick-from map; stale only when a frame brings other numbers or another map."""

    HEAVY = True
    READS_EPISODES = False  # a frame follows every batch

    def __init__(self, scene: "SceneConfig", retitle: Callable[[str], None], pace: Pace, frame: "LiveFrame", **kwargs) -> None:
        """``retitle``: puts the panel's title where the screen shows it (its pages)."""
        super().__init__(pace, frame, **kwargs)
        self.scene, self.retitle = scene, retitle
        self.view = ACTIONS
        self.show_map = False  # the pick-from map instead of the heatmap
        self.stale = True

    def compose(self) -> ComposeResult:
        yield Heatmap(id="heatmap", titled=False)
        yield Static("cursor: -", id="cursor")
        yield PickMapView(self.scene, id="pickmap")

    def reads_changed(self, before: "LiveFrame", frame: "LiveFrame") -> bool:
        return frame.heat is not before.heat or frame.picks is not before.picks

    def data(self) -> HeatmapData:
        """What the heatmap shows: the view chosen, of the newest frame's values."""
        return self.frame.heat.of(self.view)

    def toggle_map(self) -> None:
        self.show_map = not self.show_map
        self.query_one(Heatmap).display = not self.show_map
        self.query_one("#cursor").display = not self.show_map
        self.query_one(PickMapView).display = self.show_map

    def draw(self) -> None:
        if self.show_map:
            self.retitle("Pick-from map")
            self.query_one(PickMapView).show(self.frame.picks)
            return
        heat = self.query_one(Heatmap)
        data = self.data()
        self.retitle(data.title)
        heat.show(data)
        show_line(self.query_one("#cursor", Static), heat.cursor_text())

    @on(Heatmap.CursorMoved)
    def _cursor_moved(self, message: Heatmap.CursorMoved) -> None:
        self.query_one("#cursor", Static).update(message.heatmap.cursor_text())


class ChartsPanel(LivePanel):
    """The charts of the last episodes and the distance to Q*."""

    HEAVY = True

    def __init__(self, distance_title: str, pace: Pace, frame: "LiveFrame", history: "EpisodeHistory", **kwargs) -> None:
        super().__init__(pace, frame, history, **kwargs)
        self.distance_title = distance_title
        self.reading_history = False  # an opened table's episode CSV is being read
        self.stale = True

    def compose(self) -> ComposeResult:
        yield EpisodeChart("reward per episode", id="reward-chart")
        yield EpisodeChart("actions per episode", lo=0, id="actions-chart")
        yield EpisodeChart(f"success rate (last {ROLLING})", lo=0, hi=1, id="success-chart")
        yield EpisodeChart(self.distance_title, lo=0, id="distance-chart")

    def reads_changed(self, before: "LiveFrame", frame: "LiveFrame") -> bool:
        return frame.distances != before.distances or frame.qstar_note != before.qstar_note

    def set_reading(self, reading: bool) -> None:
        """While the history is read the charts say so, in them and under the panel."""
        self.reading_history = reading
        self.border_subtitle = LOADING_HISTORY if reading else ""
        self.stale = True

    def draw(self) -> None:
        h = self.history
        empty = f"({LOADING_HISTORY})" if self.reading_history else None
        self.query_one("#reward-chart", EpisodeChart).show(h.episodes, h.rewards, empty)
        self.query_one("#actions-chart", EpisodeChart).show(h.episodes, h.actions, empty)
        self.query_one("#success-chart", EpisodeChart).show(h.episodes, h.success_rate, empty)
        self._draw_distance()

    def _draw_distance(self) -> None:
        f = self.frame
        first = self.history.episodes[0] if self.history.count else 0
        shown = [(k, d) for k, d in f.distances if k >= first]  # the charts' window
        empty = f.qstar_note or f"(Q* is ready: measured now, then every {DISTANCE_EVERY} episodes)"
        if len(shown) == 1:  # a chart of one point reads as nothing: say what it is
            (k, d), = shown
            empty = f"{d:.2f} at ep {count(k)}, the one measurement so far (Q* was ready then; then every {DISTANCE_EVERY} episodes of training)"
            shown = []
        self.query_one("#distance-chart", EpisodeChart).show([k for k, _ in shown], [d for _, d in shown], empty)
