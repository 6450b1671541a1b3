"""The race screen: 2 to 4 learners train side by side on the same scene and seed
(:class:`~uarm_tui.ui.models.race.RaceSession`), each with a compact panel (episodes,
first optimal greedy policy, the greedy policy now), and their curves on shared
charts (return, success rate, distance to Q*), one colour per learner.

The race's tables are not saved: it is a comparison to watch (``uarm-tui
compare`` runs it over many seeds, headless). Esc goes back to training.
"""

from __future__ import annotations

from textual import events, on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Grid, Horizontal
from textual.screen import Screen
from textual.widgets import Footer, Static

from uarm_tui.numbers import count, plural, signed
from uarm_tui.ui.models.history import EpisodeHistory
from uarm_tui.ui.messages import QStarReady, RaceUpdated
from uarm_tui.ui.models.race import LaneUpdate, RaceSession
from uarm_tui.ui.screens.dialogs import HELP
from uarm_tui.ui.screens.sizing import adapt
from uarm_tui.ui.widgets.keybar import KeyBar
from uarm_tui.ui.widgets.lines import Line, LinesWidget, wrap
from uarm_tui.ui.widgets.multichart import COLOURS, MultiChart
from uarm_tui.ui.widgets.panel import Panel
from uarm_tui.ui.widgets.pickmap import percent

CHART_WINDOW, ROLLING = 500, 100  # as on the training screen
UI_HZ = 10


def lane_lines(u: LaneUpdate, h: EpisodeHistory, width: int) -> list[Line]:
    """A learner's panel: episodes, successes, first optimal, the greedy policy now."""
    p = u.progress
    greedy = "greedy: not tried yet"
    if u.picks is not None and u.picks.marks:
        marks = u.picks.marks
        if len(marks) == 1:
            m = marks[0]
            how = "optimal" if m.optimal else ("succeeds" if m.success else "fails")
            greedy = f"greedy: {how} in {plural(m.actions, 'action')}"
        else:
            which = "check layouts" if u.picks.check_sample is not None else "layouts"  # a uniform scene's check sample
            greedy = f"greedy: optimal on {count(u.picks.optimal)} of {count(len(marks))} {which} ({percent(u.picks.optimal, len(marks))})"
    rate = f"{100 * h.success_rate[-1]:.0f}%" if h.success_rate else "-"
    last = f"last return {signed(h.last.reward)}" if h.last is not None else "no episode yet"
    phrases = [
        (f"episode {count(p.episodes)}", "bold"),
        (f"successes {count(p.successes)}", ""),
        (f"success rate {rate}", ""),
        (last, ""),
        (f"first optimal {count(p.first_optimal) if p.first_optimal else '-'}", "bold green" if p.first_optimal else ""),
        (greedy, ""),
    ]
    if u.stopped:
        phrases.append((f"stopped: {u.stopped}", "yellow"))
    return [line for phrase in phrases for line in wrap([phrase], width)]


class LaneView(LinesWidget):
    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.update_: LaneUpdate | None = None
        self.history = EpisodeHistory(CHART_WINDOW, ROLLING)

    def show(self, u: LaneUpdate, history: EpisodeHistory) -> None:
        self.update_, self.history = u, history
        self.redraw()

    def build(self, width: int, height: int) -> list[Line]:
        if self.update_ is None:
            return [Line("starting...", "grey50")]
        return lane_lines(self.update_, self.history, width)[: height or None]

    def get_content_height(self, container, viewport, width: int) -> int:
        return len(self.build(width, 0))

    def redraw(self) -> None:
        super().redraw()
        self.refresh(layout=True)  # its height follows its lines


class RaceScreen(Screen):
    BINDINGS = [
        Binding("space", "toggle", "run", tooltip="start or pause the race"),
        Binding("escape", "back", "back", tooltip="back to training (the race's tables are not kept)"),
        Binding("q", "back", "back", show=False, tooltip="back to training"),
        HELP,
    ]

    def __init__(self, ctx, config, seed: int, names: tuple[str, ...], start: bool = True, model=None) -> None:
        """``model``: the race's own scene model (built in a worker by the caller), else built here."""
        super().__init__()
        from uarm_tui.sim.factory import PickPlaceEnv, scene_model

        self.ctx = ctx
        self.names = names
        self.actors = config.actors  # the training screen's setting; the race's lanes train serially
        model = model if model is not None else scene_model(ctx.scene)  # the race's own (its worker is its only user)
        qstar = None
        if ctx.measure_qstar:
            from uarm_tui.ui.models.qstar_watch import QStarWatch

            qstar = QStarWatch.of(ctx.scene, config.discount, model.codec.n, model.n_actions)
        self.qstar = qstar
        self.session = RaceSession(lambda: PickPlaceEnv(model=model), config, seed, names, qstar=qstar)
        self.histories = [EpisodeHistory(CHART_WINDOW, ROLLING) for _ in names]
        self.latest: list[LaneUpdate | None] = [None] * len(names)
        self.distances: list[tuple[tuple[int, float], ...]] = [()] * len(names)
        self._dirty = False
        self._start = start
        self.start_running = False  # a space pressed while the scene was prepared (PreparingScreen)
        self.layouts = len(self.session.lanes[0].env.layouts)

    def compose(self) -> ComposeResult:
        yield Static(self._title(), id="title")
        with Horizontal(id="lanes"):
            for i, name in enumerate(self.names):
                with Panel(id=f"lane-{i}", classes="panel lane", title=f"• {name}"):
                    yield LaneView(id=f"lane-view-{i}")
        with Grid(id="race-charts"):
            with Panel(classes="panel", title=f"Last {CHART_WINDOW} episodes"):
                yield MultiChart("return per episode", id="race-reward")
                yield MultiChart(f"success rate (last {ROLLING})", lo=0, hi=1, id="race-success")
            with Panel(classes="panel", title="Distance to Q*"):
                where = "" if self.layouts < 2 else (" (check layout 0)" if self.ctx.scene.layout.uniform else " (layout 0)")
                yield MultiChart(f"max |Q-Q*|, greedy path{where}", lo=0, id="race-distance")
        yield KeyBar(type(self).BINDINGS, id="keybar")
        yield Footer()

    def _title(self) -> str:
        state = "running" if self.session.running else "paused"
        serial = " · no actors" if self.actors > 1 else ""  # the race never uses actors: models/race.py
        return f"uarm-tui · race · scene {self.ctx.scene_label} · seed {self.session.seed} · {len(self.names)} learners{serial} · {state}"

    def on_mount(self) -> None:
        for i in range(len(self.names)):
            self.query_one(f"#lane-{i}").styles.border_title_color = COLOURS[i % len(COLOURS)].split()[-1]
        getattr(self.app, "sessions", []).append(self.session)
        self.worker = self._race()
        if self.qstar is not None and not self.qstar.ready and self.qstar.attempted:
            self._compute_qstar(self.qstar)
        self.set_interval(1 / UI_HZ, self._redraw)
        if self._start or self.start_running:
            self.action_toggle()

    @work(thread=True, name="race", exit_on_error=True)
    def _race(self) -> None:
        """The race's loop, until it is closed; it reports by messages (``post_message`` is thread-safe)."""
        self.session.run(lambda updates: self.post_message(RaceUpdated(updates)))

    @work(thread=True, group="qstar")
    def _compute_qstar(self, watch) -> None:
        watch.compute()
        self.post_message(QStarReady())

    @on(QStarReady)
    def _qstar_ready(self) -> None:
        self._dirty = True

    @on(events.Resize)
    def _resized(self, event: events.Resize) -> None:
        adapt(self, event.size)

    @on(RaceUpdated)
    def _race_updated(self, message: RaceUpdated) -> None:
        for u in message.updates:
            self.histories[u.lane].extend(u.batch)
            self.latest[u.lane] = u
            self.distances[u.lane] = u.distances
        self._dirty = True

    def _redraw(self, force: bool = False) -> None:
        if not (self._dirty or force):
            return
        self._dirty = False
        for i, u in enumerate(self.latest):
            if u is not None:
                self.query_one(f"#lane-view-{i}", LaneView).show(u, self.histories[i])
        hs = self.histories
        self.query_one("#race-reward", MultiChart).show([(n, h.episodes, h.rewards) for n, h in zip(self.names, hs)])
        self.query_one("#race-success", MultiChart).show([(n, h.episodes, h.success_rate) for n, h in zip(self.names, hs)])
        series = []
        for n, h, d in zip(self.names, hs, self.distances):
            first = h.episodes[0] if h.count else 0
            shown = [(k, v) for k, v in d if k >= first]
            series.append((n, [k for k, _ in shown], [v for _, v in shown]))
        note = "distance to Q* not measured here" if self.qstar is None else (None if self.qstar.ready else self.qstar.note)
        self.query_one("#race-distance", MultiChart).show(series, note)
        self.query_one("#title", Static).update(self._title())

    def action_toggle(self) -> None:
        self.session.toggle()
        self.query_one("#title", Static).update(self._title())

    def action_back(self) -> None:
        self.session.close()
        self.app.pop_screen()

    def on_unmount(self) -> None:
        self.session.close()
