"""The training screen's panels: each frame and each change of the episodes is handed to
every panel, which redraws itself when stale; a timer ticks them at most ``UI_HZ`` times
a second (a part of :class:`~.training.TrainingScreen`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeVar

from textual import on
from textual.screen import Screen

from uarm_tui.ui.messages import EpisodesFinished, FrameReady
from uarm_tui.ui.models.heatmap_model import ACTIONS, POSITIONS, HeatmapData
from uarm_tui.ui.widgets.live_panel import HEAVY_EVERY, UI_HZ, LivePanel
from uarm_tui.ui.widgets.live_panels import CHART_WINDOW, LOADING_HISTORY, ROLLING, ChartsPanel, HeatPanel, LearningPanel, ScenePanel

if TYPE_CHECKING:
    from uarm_tui.sim.config import SceneConfig
    from uarm_tui.ui.models.history import EpisodeHistory
    from uarm_tui.ui.models.live_frame import LiveFrame
    from uarm_tui.ui.models.rates import RateMeter
    from uarm_tui.ui.models.session import TrainingSession
    from uarm_tui.ui.screens.pages import Pages

__all__ = ["CHART_WINDOW", "HEAVY_EVERY", "LOADING_HISTORY", "ROLLING", "UI_HZ", "TrainingPanels"]
PANELS = ("scene-panel", "metrics-panel", "heat-panel", "charts-panel")
P = TypeVar("P", bound=LivePanel)


class TrainingPanels(Screen):
    """Hands what arrives to the panels; they decide what to redraw, and when."""

    session: "TrainingSession"
    rates: "RateMeter"
    pages: "Pages"
    table_name: str
    note: str
    panels: tuple[LivePanel, ...] = ()  # built by compose
    _frame: "LiveFrame"
    _history: "EpisodeHistory"

    def build_panels(self, scene: "SceneConfig", distance_title: str, titles: dict[str, str]) -> tuple[LivePanel, ...]:
        """The four panels, given the newest frame and episodes (``titles``: by panel id)."""
        s, f, h = self.session, self._frame, self._history

        def kw(panel_id: str) -> dict:
            return {"id": panel_id, "classes": "panel", "title": titles[panel_id]}

        self.panels = (
            ScenePanel(scene, s, f, **kw("scene-panel")),
            LearningPanel(s, self.rates, lambda: (self.table_name, self.note), f, h, **kw("metrics-panel")),
            HeatPanel(scene, lambda text: self.pages.title("heat-panel", text), s, f, **kw("heat-panel")),
            ChartsPanel(distance_title, s, f, h, **kw("charts-panel")),
        )
        return self.panels

    def panel(self, kind: type[P]) -> P:
        return next(p for p in self.panels if isinstance(p, kind))

    # --- what arrives: handed to every panel ------------------------------------------
    @property
    def frame(self) -> "LiveFrame":
        """The newest frame (setting it hands it to the panels)."""
        return self._frame

    @frame.setter
    def frame(self, frame: "LiveFrame") -> None:
        self._frame = frame
        for panel in self.panels:
            panel.take(frame)

    @property
    def history(self) -> "EpisodeHistory":
        """The episodes charted (setting another hands it to the panels)."""
        return self._history

    @history.setter
    def history(self, history: "EpisodeHistory") -> None:
        self._history = history
        for panel in self.panels:
            panel.take_history(history)

    @on(EpisodesFinished)
    def _episodes_finished(self, message: EpisodesFinished) -> None:
        self._history.extend(message.batch)
        self.rates.add(self._history.count, self._history.steps)
        self.history = self._history

    @on(FrameReady)
    def _frame_ready(self, message: FrameReady) -> None:
        self.frame = message.frame

    def _redraw(self, force: bool = False) -> None:
        """A tick: every stale panel redraws, at its own rate unless ``force``."""
        for panel in self.panels:
            panel.refresh_if_stale(force)

    def _update_metrics(self) -> None:
        self.panel(LearningPanel).draw()

    def heatmap_data(self) -> HeatmapData:
        """What the heatmap shows now (tests read it too)."""
        return self.panel(HeatPanel).data()

    def _update_heatmap(self) -> None:
        self.panel(HeatPanel).draw()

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
        heat = self.panel(HeatPanel)
        heat.view = POSITIONS if heat.view == ACTIONS else ACTIONS
        self.pages.show("heat")
        heat.draw()

    def action_page(self) -> None:
        self.pages.turn()

    def action_pickmap(self) -> None:
        """The heat panel: the Q-table heatmap, or the pick-from map."""
        heat = self.panel(HeatPanel)
        heat.toggle_map()
        self.pages.show("heat")
        heat.draw()
