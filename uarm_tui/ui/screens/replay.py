"""The replay screen: step through a recorded episode, move by move.

Position 0 is the start; position k shows the scene after action k (its move
animated along the recorded path when stepping forward), the action and
whether it explored, its reward and the rule that decided it, and the
Q-values the agent saw when it chose it, the chosen action marked ``>``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from rich.table import Table
from rich.text import Text
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual import events, on
from textual.containers import Grid
from textual.screen import Screen
from textual.widgets import Footer, Static

from uarm_tui.errors import UarmError
from uarm_tui.sim.factory import Lattice
from uarm_tui.sim.interface import Outcome
from uarm_tui.replay.frames import replay_layout
from uarm_tui.ui.models.frames import SceneFrame, caption_of, move_frames, rule_text, snapshot_of, start_snapshot
from uarm_tui.ui.models.heatmap_model import HeatmapData, action_view
from uarm_tui.numbers import count, plural, seconds, signed
from uarm_tui.ui.models.pace import DEFAULT_PACE, next_pace
from uarm_tui.ui.models.play import HUMAN
from uarm_tui.ui.screens.dialogs import HELP, FilePicker
from uarm_tui.ui.screens.pages import Page, Pages
from uarm_tui.ui.screens.sizing import adapt
from uarm_tui.ui.widgets.heatmap import Heatmap
from uarm_tui.ui.widgets.keybar import KeyBar
from uarm_tui.ui.widgets.panel import Panel
from uarm_tui.ui.widgets.scene_view import SceneView

TICK = 1 / 20  # animation frame interval, s
# small terminals: one page of panels at a time (tab turns the page)
REPLAY_PAGES = (
    Page("scene", "scene & step", ("replay-scene-panel", "step-panel")),
    Page("heat", "Q-values", ("replay-heat-panel",)),
)


class ReplayScreen(Screen):
    BINDINGS = [
        # priority: the heatmap's cursor keeps shift+arrows, plain arrows step
        Binding("left", "step(-1)", "back", tooltip="previous step", priority=True),
        Binding("right", "step(1)", "forward", tooltip="next step (its move animated)", priority=True),
        Binding("home", "jump(0)", "start", tooltip="jump to the start", priority=True),
        Binding("end", "jump(-1)", "end", tooltip="jump to the last step", priority=True),
        Binding("space", "play", "play/pause", tooltip="play or pause"),
        Binding("minus", "pace(1)", "slower", tooltip="play slower"),
        Binding("plus,equals_sign", "pace(-1)", "faster", tooltip="play faster"),
        Binding("o", "open", "open", tooltip="open another replay from replays/"),
        Binding("tab", "page", "panels", show=False, tooltip="small terminals: show the next panels (one page at a time)"),
        Binding("escape,q", "back", "back", tooltip="leave the replay"),
        HELP,
    ]

    def __init__(self, replay, replay_dir: Path | None = None, standalone: bool = False) -> None:
        super().__init__()
        self.replay = replay
        self.replay_dir = replay_dir or Path("replays")
        self.standalone = standalone
        self.lattice = Lattice(replay.scene)
        self.steps = replay.steps
        self.start_layout = replay_layout(replay)
        self.position = 0
        self.playing = False
        self.pace = DEFAULT_PACE
        self._pending: list[SceneFrame] = []
        self._held = 0.0
        self.pages = Pages(self, REPLAY_PAGES, {"replay-scene-panel": "Scene", "step-panel": "Step"})

    def compose(self) -> ComposeResult:
        yield Static(self._title(), id="title")
        with Grid(id="replay"):
            with Panel(id="replay-scene-panel", classes="panel", title="Scene"):
                yield SceneView(self.replay.scene, self._frame_at(0), id="replay-scene")
            with Panel(id="step-panel", classes="panel", title="Step"):
                yield Static(id="step-info")
            with Panel(id="replay-heat-panel", classes="panel", title="Q-values of this step"):
                yield Heatmap(id="replay-heatmap", titled=False)
                yield Static("cursor: -", id="replay-cursor")
        yield KeyBar(type(self).BINDINGS, id="keybar")
        yield Footer()

    def _title(self) -> str:
        """The file, then how the episode went; the rest (what kind of episode, tag,
        seed) as far as the terminal is wide."""
        h = self.replay.header
        o = h["outcome"]
        kind = "greedy test" if h.get("greedy") else f"training episode {count(h['episode'])}"
        parts = [
            f"replay {self.replay.path.name}",
            f"{Outcome.of(o['success'], o['truncated'])}, return {signed(o['return'])} in {plural(o['actions'], 'action')}",
            kind,
            f"agent {h.get('agent', '?')}",
            f"seed {h['seed']}",
            str(h["tag"]),
        ]
        room = max(self.app.size.width - 2, 20)  # the title bar's padding
        title = parts[0]
        for part in parts[1:]:
            if len(title) + 3 + len(part) > room:
                break
            title += " · " + part
        return title

    def on_mount(self) -> None:
        self.query_one(Heatmap).focus()
        self.set_interval(TICK, self._tick)
        self._show()

    @on(events.Resize)
    def _resized(self, event: events.Resize) -> None:
        adapt(self, event.size)
        self.pages.resized(event.size)
        self.query_one("#title", Static).update(self._title())

    # --- what a position shows ----------------------------------------------------------
    def _frame_at(self, k: int) -> SceneFrame:
        if k == 0:
            start = start_snapshot(self.replay.scene, self.start_layout, self.replay.header.get("start"))
            return SceneFrame(start, caption="start (before step 1)", layout=self.start_layout)
        rec = self.steps[k - 1]
        return SceneFrame(snapshot_of(rec), tuple(rec.path), caption_of(rec, len(self.steps), chooser=self._chooser), layout=self.start_layout)

    def heatmap_data(self) -> HeatmapData:
        k = max(self.position, 1)
        rec = self.steps[k - 1]
        title = "Q-values before step 1 (at the start)" if self.position == 0 else f"Q-values when choosing step {k}"
        note = "> taken  (a person chose: no Q-values)" if self.by_person else "> taken  * greedy"
        data = action_view(self.lattice, rec.q_values, title, chosen=rec.action, note=note)
        return data.without_values() if self.by_person else data

    @property
    def _chooser(self) -> str | None:
        """How a step's caption says who chose it: a person, or (None) explored/exploited."""
        return "chosen by a person" if self.by_person else None

    @property
    def by_person(self) -> bool:
        """Was this episode played by a person (play mode)?"""
        return self.replay.header.get("agent") == HUMAN

    def step_text(self) -> Table:
        t = Table.grid(padding=(0, 1))
        t.add_column(style="grey62", no_wrap=True)
        t.add_column()
        n = len(self.steps)
        k = self.position
        t.add_row("position", f"{'start' if k == 0 else f'step {k}'} of {n}   pace {seconds(self.pace)}/step{'   PLAYING' if self.playing else ''}")
        if k == 0:
            t.add_row("action", "(none yet)")
        else:
            rec = self.steps[k - 1]
            t.add_row("action", f"{rec.label}")
            if self.by_person:
                t.add_row("chosen by", Text("a person (play mode)", style="bold magenta"))
            else:
                t.add_row("chosen by", Text("EXPLORATION (random)", style="bold deep_sky_blue1") if rec.explored else Text("exploitation (best Q)"))
            t.add_row("reward", Text(signed(rec.reward), style="bold green" if rec.reward > 0 else "bold red"))
            t.add_row("rule", f"{rec.rule} {rec.rule_name}: {rule_text(rec.rule)}")
            so_far = sum(s.reward for s in self.steps[:k])
            t.add_row("return", f"{signed(so_far)} so far (episode: {signed(self.replay.outcome['return'])})")
        t.add_row("steps", _timeline(self.steps, k))
        return t

    def _show(self) -> None:
        self.query_one("#step-info", Static).update(self.step_text())
        heat = self.query_one(Heatmap)
        data = self.heatmap_data()
        self.pages.title("replay-heat-panel", data.title)
        heat.show(data)
        self.query_one("#replay-cursor", Static).update(heat.cursor_text())

    @on(Heatmap.CursorMoved)
    def _cursor_moved(self, message: Heatmap.CursorMoved) -> None:
        self.query_one("#replay-cursor", Static).update(message.heatmap.cursor_text())

    # --- moving ----------------------------------------------------------------------------
    def go(self, k: int, animate: bool) -> None:
        k = max(0, min(len(self.steps), k))
        before = self._frame_at(self.position).snapshot
        forward = k == self.position + 1
        self.position = k
        scene = self.query_one(SceneView)
        if animate and forward and k > 0:
            frames_per_move = max(1, round(min(self.pace, 0.6) / TICK))
            rec = self.steps[k - 1]
            self._pending = [dataclasses.replace(f, layout=self.start_layout) for f in move_frames(before, rec, frames_per_move, caption_of(rec, len(self.steps), chooser=self._chooser))]
            scene.show(self._pending.pop(0))
        else:
            self._pending = []
            scene.show(self._frame_at(k))
        self._show()

    @property
    def animating(self) -> bool:
        return bool(self._pending)

    def _tick(self) -> None:
        if self._pending:
            self.query_one(SceneView).show(self._pending.pop(0))
            return
        if self.playing:
            self._held += TICK
            if self._held >= self.pace / 2:
                self._held = 0.0
                if self.position >= len(self.steps):
                    self.playing = False
                    self._show()
                else:
                    self.go(self.position + 1, animate=True)

    def action_step(self, delta: int) -> None:
        self.playing = False
        self.go(self.position + delta, animate=delta > 0)

    def action_jump(self, where: int) -> None:
        self.playing = False
        self.go(len(self.steps) if where < 0 else where, animate=False)

    def action_play(self) -> None:
        if not self.playing and self.position >= len(self.steps):
            self.go(0, animate=False)
        self.playing = not self.playing
        self._held = 0.0
        self._show()

    def action_pace(self, direction: int) -> None:
        self.pace = next_pace(self.pace, direction)
        self._show()

    def action_page(self) -> None:
        self.pages.turn()

    def action_open(self) -> None:
        self.playing = False
        open_replay_picker(self.app, self.replay_dir, replace=self)

    def action_back(self) -> None:
        if self.standalone:
            self.app.exit()
        else:
            self.app.pop_screen()


def _timeline(steps, k: int) -> Text:
    """One mark per step (+ reward green, - red, explored ◆), the current one highlighted."""
    out = Text(no_wrap=False)
    for i, s in enumerate(steps, start=1):
        ch = "◆" if s.explored else "●"
        style = ("green" if s.reward > 0 else "red") + (" reverse bold" if i == k else "")
        out.append(ch, style)
    return out


def _about(header: dict) -> str:
    o = header["outcome"]
    what = Outcome.of(o["success"], o["truncated"])
    return f"{header['tag']}, episode {count(header['episode'])}, {what} {signed(o['return'])} in {count(o['actions'])}"


def open_replay_picker(app: App, directory: Path, replace: Screen | None = None) -> None:
    """List the valid replays of ``directory`` (off the event loop), then open the
    chosen one (in place of ``replace``, if given): the app's workers do both."""
    app.list_replays(directory, replace)


def replay_entries(directory: Path) -> list[tuple[Path, str]]:
    """The picker's lines: every valid replay of ``directory`` with a line about it."""
    from uarm_tui.replay.listing import list_replays

    try:
        return [(p, _about(h)) for p, h in list_replays(directory)]
    except UarmError:
        return []
