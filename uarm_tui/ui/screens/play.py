"""The play screen: you choose every action of one episode, with the report's lattice actions.

Arrow keys move a target cursor over the lattice in x and y, ``u`` / ``d``
change its height, enter moves the gripper there; ``e`` engages, ``r``
releases (disengages). Each action goes through the environment and physics
the learner uses, and the scene, the reward and the rule that decided it are
shown after each one. At the end: your actions and return beside the exact
optimum and the current greedy policy's (``you: 7 actions, +8 · optimum: 5,
+12 · the arm: 5, +12``), and the episode is saved as a replay of agent
``human``.

With relative moves (``[scene] actions = "relative"``) there is no cursor:
:class:`RelativePlayScreen` steps the gripper one lattice step per key (arrows
for -x/+x/+y/-y, ``u`` or page up for up, ``d`` or page down for down);
:func:`play_screen` picks the screen for the scene.
"""

from __future__ import annotations

import threading
from pathlib import Path

from textual import events, on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Grid
from textual.screen import Screen
from textual.widgets import Footer, Static

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.interface import Outcome
from uarm_tui.ui.models.frames import rule_text
from uarm_tui.numbers import count, signed
from uarm_tui.ui.models.play import PlayEpisode, Score, benchmarks, comparison, save_play_replay
from uarm_tui.ui.messages import PlayFinished
from uarm_tui.ui.screens.dialogs import HELP
from uarm_tui.ui.screens.sizing import adapt
from uarm_tui.ui.widgets.keybar import KeyBar
from uarm_tui.ui.widgets.lines import Line, LinesWidget, wrap
from uarm_tui.ui.widgets.panel import Panel
from uarm_tui.ui.widgets.scene_view import SceneView

TABLE_WAIT = 10.0  # seconds to wait for the worker's copy of the table


class PlayInfo(LinesWidget):
    """How to play, where the cursor is, and how the episode goes."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.rows: list[tuple[str, str, str]] = []  # label, text, style

    def show(self, rows: list[tuple[str, str, str]]) -> None:
        self.rows = rows
        self.redraw()

    def build(self, width: int, height: int) -> list[Line]:
        out: list[Line] = []
        for label, text, style in self.rows:
            out += wrap([(text, style)], width, first=Line(label.ljust(9), "grey62"), indent=" " * 9)
        return out


class PlayScreen(Screen):
    # none of these is a priority binding: priority keys are handled before the
    # others still queued, which would reorder quick presses (aim, aim, move)
    BINDINGS = [
        Binding("left", "aim(-1, 0, 0)", "aim", show=False, tooltip="play: cursor left (x)"),
        Binding("right", "aim(1, 0, 0)", "aim", show=False, tooltip="play: cursor right (x)"),
        Binding("up", "aim(0, 1, 0)", "aim", show=False, tooltip="play: cursor up (y)"),
        Binding("down", "aim(0, -1, 0)", "aim", show=False, tooltip="play: cursor down (y)"),
        Binding("enter", "move", "move there", tooltip="play: move the gripper to the cursor"),
        Binding("u", "aim(0, 0, 1)", "higher", tooltip="play: cursor one level higher"),
        Binding("d", "aim(0, 0, -1)", "lower", tooltip="play: cursor one level lower"),
        Binding("e", "engage", "engage", tooltip="play: engage the gripper"),
        Binding("r", "release", "release", tooltip="play: disengage the gripper"),
        Binding("escape,q", "leave", "back", tooltip="back to training"),
        HELP,
    ]

    def __init__(self, scene: SceneConfig, learn: LearnConfig, seed: int, agent: str, replay_dir: Path, episodes: int, session=None, scene_name: str | None = None) -> None:
        super().__init__()
        from uarm_tui.ui.models.scene_names import scene_label

        self.scene_name = scene_name or scene_label(scene)
        self.scene, self.learn, self.seed, self.agent = scene, learn, seed, agent
        self.replay_dir = replay_dir
        self.episodes = episodes  # the table's training episodes (named in the replay)
        self.session = session
        self.play = PlayEpisode(scene, seed, episodes)
        self.result_line = ""
        self.saved: Path | None = None
        self.note = ""
        self._table = None
        self._table_ready = threading.Event()

    def compose(self) -> ComposeResult:
        yield Static(f"uarm-tui · play · you choose every action · scene {self.scene_name}", id="title")
        with Grid(id="play"):
            with Panel(id="play-scene-panel", classes="panel", title="Scene"):
                yield SceneView(self.scene, self.play.frame(), id="play-scene")
            with Panel(id="play-panel", classes="panel", title="Your episode"):
                yield PlayInfo(id="play-info")
        yield KeyBar(type(self).BINDINGS, id="keybar")
        yield Footer()

    def on_mount(self) -> None:
        if self.session is not None:  # a private copy of the table, for "the arm"
            self.session.ask(lambda run: run.values.copy(), self._got_table)
        else:
            self._table_ready.set()
        self._show()

    @on(events.Resize)
    def _resized(self, event: events.Resize) -> None:
        adapt(self, event.size)

    def _got_table(self, table) -> None:  # on the training worker
        self._table = table
        self._table_ready.set()

    # --- drawing -----------------------------------------------------------------------
    KEYS_TEXT = "arrows aim in x and y, u/d higher/lower, enter moves there; e engages, r releases; esc leaves"

    def where_rows(self) -> list[tuple[str, str, str]]:
        """The rows about where the next move goes (the target cursor)."""
        p = self.play
        if p.done:
            return [("target", "-", "bold magenta")]
        x, y, z = p.target
        return [("target", f"+ at ({x:.2f}, {y:.2f}, {z:.2f})", "bold magenta")]

    def info_rows(self) -> list[tuple[str, str, str]]:
        p = self.play
        rows = [
            ("keys", self.KEYS_TEXT, "grey62"),
            *self.where_rows(),
            ("actions", f"{count(len(p.records))} of at most {count(self.scene.max_actions)}", ""),
            ("return", signed(p.reward), ""),
        ]
        if p.records:
            rec = p.records[-1]
            rows.append(("last", f"{rec.label}: reward {signed(rec.reward)}", "bold green" if rec.reward > 0 else "bold red"))
            rows.append(("rule", f"{rec.rule} {rec.rule_name}: {rule_text(rec.rule)}", ""))
        if p.done:
            rows.append(("outcome", f"{Outcome.of(p.success, p.truncated)}", "bold green" if p.success else "bold red"))
            rows.append(("compare", self.result_line or "working out the optimum and the arm's episode...", "bold"))
            if self.saved is not None:
                rows.append(("replay", f"saved {self.saved}", "grey62"))
            if self.note:
                rows.append(("note", self.note, "italic"))
            rows.append(("", "esc: back to training", "grey62"))
        return rows

    def _show(self) -> None:
        self.query_one(SceneView).show(self.play.frame())
        self.query_one(PlayInfo).show(self.info_rows())

    # --- actions -----------------------------------------------------------------------
    def action_aim(self, dx: int, dy: int, dz: int) -> None:
        if not self.play.done:
            self.play.move_cursor(dx, dy, dz)
            self._show()

    def _act(self, do) -> None:
        if self.play.done:
            return
        do()
        self._show()
        if self.play.done:
            self._finish()

    def action_move(self) -> None:
        self._act(self.play.move)

    def action_engage(self) -> None:
        self._act(self.play.engage)

    def action_release(self) -> None:
        self._act(self.play.disengage)

    def action_leave(self) -> None:
        self.app.pop_screen()

    @work(thread=True, exclusive=True, group="play-end")
    def _finish(self) -> None:
        """The optimum, the arm's greedy episode and the replay: a moment's work, off the loop."""
        self._table_ready.wait(TABLE_WAIT)
        drawn = (self.play.env.model, self.play.layout) if self.play.drawn else None  # a uniform scene's own draw
        optimum, arm = benchmarks(self.scene, self.learn, self.seed, self.agent, self._table, self.play.layout["index"], drawn)
        line = comparison(self.play.score(), optimum, arm)
        saved, note = None, ""
        try:
            saved = save_play_replay(self.replay_dir, self.play, self.learn, self.seed, self.episodes)
        except (UarmError, ValueError) as exc:
            note = f"replay not saved: {exc}"
        self.post_message(PlayFinished(line, saved, note))

    @on(PlayFinished)
    def _finished(self, message: PlayFinished) -> None:
        line, saved, note = message.line, message.saved, message.note
        self.result_line, self.saved, self.note = line, saved, note
        self._show()
        if saved is not None:
            self.notify(f"saved {saved}", title="your episode")

    @property
    def finished(self) -> bool:
        """Has the end of the episode been worked out (comparison shown, replay tried)?"""
        return bool(self.result_line)


class RelativePlayScreen(PlayScreen, inherit_bindings=False):
    """Play mode with relative moves: each key is one lattice step of the gripper."""

    BINDINGS = [
        Binding("left", "step(0, -1)", "-x", tooltip="play: one step along -x"),
        Binding("right", "step(0, 1)", "+x", tooltip="play: one step along +x"),
        Binding("up", "step(1, 1)", "+y", tooltip="play: one step along +y"),
        Binding("down", "step(1, -1)", "-y", tooltip="play: one step along -y"),
        Binding("u,pageup", "step(2, 1)", "up", tooltip="play: one step up"),
        Binding("d,pagedown", "step(2, -1)", "down", tooltip="play: one step down"),
        Binding("e", "engage", "engage", tooltip="play: engage the gripper"),
        Binding("r", "release", "release", tooltip="play: disengage the gripper"),
        Binding("escape,q", "leave", "back", tooltip="back to training"),
        HELP,
    ]
    KEYS_TEXT = "one step per key: arrows -x/+x/+y/-y, u or page up: up, d or page down: down; e engages, r releases; esc leaves"

    def where_rows(self) -> list[tuple[str, str, str]]:
        p = self.play
        if p.done:
            return []
        x, y, z = p.snapshot.gripper
        rows = [("gripper", f"at ({x:.2f}, {y:.2f}, {z:.2f})", "bold")]
        blocked = p.blocked_moves()
        if blocked:
            rows.append(("blocked", f"{', '.join(blocked)} (would cost a move and stay put)", "grey62"))
        return rows

    def action_step(self, axis: int, sign: int) -> None:
        self._act(lambda: self.play.step_move(axis, sign))


def play_screen(scene: SceneConfig, learn: LearnConfig, seed: int, agent: str, replay_dir: Path, episodes: int, session=None, scene_name: str | None = None) -> PlayScreen:
    """The play screen for ``scene``: a target cursor (lattice actions) or one step per key (relative moves)."""
    cls = RelativePlayScreen if scene.relative else PlayScreen
    return cls(scene, learn, seed, agent, replay_dir, episodes, session, scene_name)


__all__ = ["PlayScreen", "RelativePlayScreen", "PlayInfo", "Score", "play_screen"]
