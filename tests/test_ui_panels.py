"""The training screen's panels on their own (issue 30): a panel handed a frame redraws
itself from it, without the screen, when what it reads changed and at its own rate."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

from textual.app import App

from tests.ui_helpers import run_async, settle
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run_state import RunState
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.ui.models.frames import SceneFrame, start_snapshot
from uarm_tui.ui.models.heatmap_model import HeatViews
from uarm_tui.ui.models.history import EpisodeHistory, EpisodeSummary
from uarm_tui.ui.models.live_frame import ready_frame
from uarm_tui.ui.models.rates import RateMeter
from uarm_tui.ui.models.session import TrainingSession
from uarm_tui.ui.widgets.heatmap import Heatmap
from uarm_tui.ui.widgets.live_panel import HEAVY_EVERY
from uarm_tui.ui.widgets.live_panels import ChartsPanel, HeatPanel, LearningPanel, ScenePanel
from uarm_tui.ui.widgets.metrics import MetricsPanel
from uarm_tui.ui.widgets.scene_view import SceneView
from uarm_tui.ui.widgets.strip import EpisodeStrip

SCENE = SceneConfig()


def _first_frame():
    env = PickPlaceEnv(SCENE)
    return TrainingSession(env, RunState(LearnConfig(), 0)).between_frame(ready_frame(env, "ready"))


def _counting(panel) -> list[int]:
    """Counts the panel's redraws (it calls ``self.draw``: this instance's, once patched)."""
    drawn = [0]
    draw = panel.draw

    def counted() -> None:
        drawn[0] += 1
        draw()

    panel.draw = counted
    return drawn


class PanelsApp(App):
    """The panels alone: no training screen, no session, no timer."""

    def __init__(self, *panels) -> None:
        super().__init__()
        self.panels = panels

    def compose(self):
        yield from self.panels


@run_async
async def test_a_panel_given_a_frame_redraws_itself_from_it_at_its_own_rate():
    first = _first_frame()
    pace = SimpleNamespace(running=True, animated=False)  # full speed
    titles: list[str] = []
    scene = ScenePanel(SCENE, pace, first, id="scene-panel")
    heat = HeatPanel(SCENE, titles.append, pace, first, id="heat-panel")
    charts = ChartsPanel("distance to Q*", pace, first, EpisodeHistory(500, 100), id="charts-panel")
    async with PanelsApp(scene, heat, charts).run_test(size=(120, 60)) as pilot:
        await settle(pilot)
        for panel in (scene, heat, charts):
            panel.refresh_if_stale(force=True)  # what was stale at the start
        drawn = {p: _counting(p) for p in (scene, heat, charts)}

        # the scene: at full speed the newest frame at the next tick, once
        moved = dataclasses.replace(first, scene=SceneFrame(start_snapshot(SCENE), caption="the second frame"))
        scene.take(moved)
        assert drawn[scene] == [0]
        scene.refresh_if_stale()
        scene.refresh_if_stale()
        assert drawn[scene] == [1] and "the second frame" in scene.query_one(SceneView).text

        # the heatmap: new numbers, drawn at full speed at most every HEAVY_EVERY-th tick
        def numbers(title: str) -> HeatViews:
            return HeatViews(dataclasses.replace(first.heat.actions, title=title), first.heat.positions)

        heat.take(dataclasses.replace(moved, heat=numbers("other numbers")))
        ticks = 0
        while drawn[heat] == [0] and ticks <= HEAVY_EVERY:
            heat.refresh_if_stale()
            ticks += 1
        assert drawn[heat] == [1] and 1 <= ticks <= HEAVY_EVERY
        assert titles[-1] == "other numbers" and heat.query_one(Heatmap).data.title == "other numbers"
        other = numbers("newer numbers")
        heat.take(dataclasses.replace(moved, heat=other))
        counts = []
        for _ in range(2 * HEAVY_EVERY):
            heat.refresh_if_stale()
            counts.append(drawn[heat][0])
        assert counts == [1] * (HEAVY_EVERY - 1) + [2] * (HEAVY_EVERY + 1) and titles[-1] == "newer numbers"

        # a frame that changes what a panel does not read leaves it as it is
        charts.take(dataclasses.replace(moved, heat=other))
        heat.take(dataclasses.replace(heat.frame, distances=((1, 0.5),)))
        for _ in range(HEAVY_EVERY):
            for panel in (heat, charts):
                panel.refresh_if_stale()
        assert drawn[heat] == [2] and drawn[charts] == [0]

        # paused: a frame is drawn as soon as it is taken, heavy or not
        pace.running = False
        scene.take(dataclasses.replace(moved, scene=SceneFrame(start_snapshot(SCENE), caption="paused")))
        charts.take(dataclasses.replace(moved, distances=((1, 0.5), (2, 0.25))))
        assert drawn[scene] == [2] and "paused" in scene.query_one(SceneView).text
        assert drawn[charts] == [1] and "last 0.25" in charts.query_one("#distance-chart").text


@run_async
async def test_the_learning_panel_draws_its_numbers_every_tick_while_running_and_its_strip_at_the_heavy_rate():
    env = PickPlaceEnv(SCENE)
    session = TrainingSession(env, RunState(LearnConfig(), 0))
    first = session.between_frame(ready_frame(env, "ready"))
    panel = LearningPanel(session, RateMeter(), lambda: ("a table", ""), first, EpisodeHistory(500, 100), id="metrics-panel")
    async with PanelsApp(panel).run_test(size=(100, 30)) as pilot:
        await settle(pilot)
        panel.refresh_if_stale(force=True)
        numbers = _counting(panel)
        strip = panel.query_one(EpisodeStrip)
        shown: list[tuple[str, ...]] = []
        show = strip.show
        strip.show = lambda outcomes: (shown.append(tuple(outcomes)), show(outcomes))
        for _ in range(HEAVY_EVERY):
            panel.refresh_if_stale()
        assert numbers == [0] and shown == []  # paused, nothing new: nothing redrawn

        session.running = True  # as the session says while it trains at full speed (no worker here)
        history = EpisodeHistory(500, 100)
        history.extend(tuple(EpisodeSummary(k, True, 0, 12.0, 4, 0.0, 0, False) for k in range(1, 4)))
        panel.take_history(history)
        ticks = 0
        while not shown and ticks <= HEAVY_EVERY:
            panel.refresh_if_stale()
            ticks += 1
        assert shown == [tuple(history.outcomes)] and numbers == [ticks] and 1 <= ticks <= HEAVY_EVERY
        history.extend((EpisodeSummary(4, False, 2, -3.0, 9, 0.5, 0, True),))
        panel.take_history(history)
        for _ in range(HEAVY_EVERY - 1):
            panel.refresh_if_stale()
        assert len(shown) == 1 and numbers == [ticks + HEAVY_EVERY - 1]  # the numbers every tick, the strip not yet
        panel.refresh_if_stale()
        assert shown[-1] == tuple(history.outcomes) and len(shown[-1]) == 4
        assert "a table" in panel.query_one(MetricsPanel).text and "RUNNING" in panel.query_one(MetricsPanel).text
