"""The dashboard application, and the two ways into it (``uarm-tui tui`` and
``uarm-tui replay PATH``).

The command palette (ctrl+p) lists every key of the current screen, built from
the screen's own bindings, so the footer, the palette and the keys never disagree;
``?`` shows the same keys on one screen (with those of the focused widget, such as
the heatmap's cursor, and the app's own).
"""

from __future__ import annotations

import dataclasses
import functools
import sys
from pathlib import Path
from typing import Iterable

from textual import on, work
from textual.app import App, SystemCommand
from textual.screen import Screen

from uarm_tui.learn.agents import DEFAULT_LEARNER
from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.errors import UarmError
from uarm_tui.ui.messages import ReplayLoaded, ReplaysListed
from uarm_tui.ui.models.context import DashboardContext

UI_DIR = Path(__file__).parent
# The training worker is a Python thread; the event loop needs the GIL back after
# every wait. With CPython's default 5 ms switch interval each of those waits can
# last 5 ms and a key press crosses several of them (~100 ms in all); at 1 ms keys
# answer in a few ms and training keeps ~3/4 of its speed (bench/bench_ui.py).
SWITCH_INTERVAL = 0.001
STYLES = ["widgets.tcss", "dashboard.tcss", "replay.tcss", "dialogs.tcss"]


class UarmApp(App):
    TITLE = "uarm-tui"
    CSS_PATH = [str(UI_DIR / name) for name in STYLES]
    ENABLE_COMMAND_PALETTE = True

    def __init__(self, ctx: DashboardContext | None = None, replay=None) -> None:
        super().__init__()
        self.ctx = ctx
        self.replay = replay
        self.sessions: list = []  # training sessions started here, closed for sure at the end
        if ctx is not None:
            start_resource_tracker()  # before Textual captures stderr: parallel actors need it

    def close_sessions(self) -> None:
        """Stop every training worker and Q* computation: the interpreter waits for worker threads at exit."""
        from uarm_tui.ui.models.qstar_watch import stop_all

        for session in self.sessions:
            session.close()
        stop_all()

    def on_mount(self) -> None:
        self._switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL)
        if self.replay is not None:
            from uarm_tui.ui.screens.replay import ReplayScreen

            self.push_screen(ReplayScreen(self.replay, self.ctx.replay_dir if self.ctx else None, standalone=True))
        else:
            from uarm_tui.ui.screens.preparing import PreparingScreen
            from uarm_tui.ui.screens.training import TrainingScreen

            assert self.ctx is not None  # the scene's model is built first, in a worker, unless one is shared
            self.push_screen(TrainingScreen(self.ctx) if self.ctx.model is not None else PreparingScreen(self.ctx, TrainingScreen))

    def on_unmount(self) -> None:
        self.close_sessions()
        sys.setswitchinterval(getattr(self, "_switch_interval", 0.005))

    async def action_quit(self) -> None:
        """Every way of quitting (q, ctrl+q, the palette) asks the training screen
        first, which confirms before unsaved learning is discarded."""
        from uarm_tui.ui.screens.training import TrainingScreen

        training = next((s for s in self.screen_stack if isinstance(s, TrainingScreen)), None)
        if training is None:
            self.exit()
            return
        while self.screen is not training:
            self.pop_screen()
        training.action_quit()

    # --- opening replays (from the training and the replay screens) ---------------------
    @work(thread=True, group="replay-list")
    def list_replays(self, directory: Path, replace: Screen | None = None) -> None:
        """Read the valid replays of ``directory`` off the event loop, then offer them."""
        from uarm_tui.ui.screens.replay import replay_entries

        self.post_message(ReplaysListed(directory, replay_entries(directory), replace))

    @on(ReplaysListed)
    def _replays_listed(self, message: ReplaysListed) -> None:
        from uarm_tui.ui.screens.dialogs import FilePicker

        d = message.directory
        picker = FilePicker(f"Open a replay from {d}/", message.entries, f"no replays in {d}/ (uarm-tui train records some)")
        self.push_screen(picker, lambda path: path is not None and self._load_replay(path, d, message.replace))

    @work(thread=True, group="replay-load")
    def _load_replay(self, path: Path, directory: Path, replace: Screen | None) -> None:
        from uarm_tui.replay.format import load_replay

        try:
            replay = load_replay(path)
        except UarmError as exc:
            self.notify(str(exc), title="cannot open replay", severity="error", timeout=8)  # thread-safe
            return
        self.post_message(ReplayLoaded(replay, directory, replace))

    @on(ReplayLoaded)
    def _replay_loaded(self, message: ReplayLoaded) -> None:
        from uarm_tui.ui.screens.replay import ReplayScreen

        replace = message.replace
        screen = ReplayScreen(message.replay, message.directory, bool(replace and replace.standalone))
        if replace is not None:
            self.switch_screen(screen)
        else:
            self.push_screen(screen)

    def notify(self, message: str, *, title: str = "", severity="information", timeout: float | None = None, markup: bool = True) -> None:
        """One line where it fits (``table saved: saved ...``): the title leads the
        message instead of taking a row of its own (see widgets.tcss: where toasts go)."""
        text = f"{title}: {message}" if title else message
        super().notify(text, title="", severity=severity, timeout=timeout, markup=markup)

    def get_system_commands(self, screen: Screen) -> Iterable[SystemCommand]:
        """The screen's keys, then Textual's commands less those the keys already
        offer (one "Quit", one help: ``?`` rather than Textual's "Keys" panel)."""
        bindings = list(getattr(type(screen), "BINDINGS", ()))
        for binding in bindings:
            key = self.get_key_display(dataclasses.replace(binding, key=binding.key.split(",")[0], key_display=None))
            what = binding.tooltip or binding.description
            yield SystemCommand(what[0].upper() + what[1:], f"key: {key}", functools.partial(screen.run_action, binding.action))
        offered = {b.action.removeprefix("app.") for b in bindings}
        covered = {"Quit"} if "quit" in offered else set()
        if "help" in offered:
            covered.add("Keys")
        yield from (c for c in super().get_system_commands(screen) if c.title not in covered)

    def action_help(self) -> None:
        """``?``: the keys of the screen below, in a dialog."""
        from uarm_tui.ui.screens.dialogs import HelpScreen

        screen = self.screen
        name = type(screen).__name__.removesuffix("Screen").lower() or "this"
        self.push_screen(HelpScreen(f"Keys of the {name} screen", screen_keys(self, screen)))


APP_KEYS = {  # the app's own keys that ? lists (not focus, copy, scrolling), in its words
    "command_palette": "the command palette: every command of this screen, searchable",
    "quit": "quit (the training screen asks first if learning is unsaved)",
}


def screen_keys(app: App, screen: Screen) -> list[tuple[str, str]]:
    """Every key of ``screen`` as ``(keys, what it does)``: its own, then the focused
    widget's own (the heatmap's cursor), then the app's palette and quit keys; one
    line per action, alternative keys joined by ``/``."""
    focused = screen.focused
    mine = {b.action for b in getattr(type(screen), "BINDINGS", ())}
    widget = {b.action for b in vars(type(focused)).get("BINDINGS", ())} if focused is not None else set()

    def described(active) -> tuple[int, str] | None:
        b = active.binding
        if active.node is screen and b.action in mine:
            return 0, b.tooltip or b.description
        if focused is not None and active.node is focused and b.action in widget:
            return 1, b.tooltip or b.description
        if active.node is app and b.action in APP_KEYS:
            return 2, APP_KEYS[b.action]
        return None

    rows: dict[tuple[int, int, str], tuple[list[str], str]] = {}
    for key, active in screen.active_bindings.items():
        found = described(active)
        if found is None or not found[1]:
            continue
        rank, what = found
        keys, _ = rows.setdefault((rank, id(active.node), active.binding.action), ([], what[0].upper() + what[1:]))
        shown = app.get_key_display(dataclasses.replace(active.binding, key=key, key_display=None))
        if shown not in keys:
            keys.append(shown)
    return [(" / ".join(keys), what) for _, (keys, what) in sorted(rows.items(), key=lambda kv: kv[0][0])]


def run_dashboard(
    scene: SceneConfig, learn: LearnConfig, table_path: Path | None, seed: int, *, loaded=None, agent: str = DEFAULT_LEARNER,
    config: Path | None = None, view_chosen: bool = False,
) -> int:
    """Open the training screen. ``table_path`` is loaded (and validated) here unless
    the caller passes it already ``loaded``; a bad table raises UarmError before
    the terminal is taken over. ``config``: the file the scene came from (its name
    is the scene's in the header); ``view_chosen``: the file or the table set the
    scene's observation, so the learner picker offers only the learners of that view."""
    if table_path is not None and loaded is None:
        from uarm_tui.learn.storage import load_table

        loaded = load_table(table_path, scene)
    if loaded is not None:
        agent = loaded.agent
    app = UarmApp(DashboardContext(scene, learn, seed, agent, loaded, measure_qstar=True, config=config, view_chosen=view_chosen))
    try:
        app.run()
    finally:
        app.close_sessions()
    return 0


def start_resource_tracker() -> None:
    """Start multiprocessing's resource tracker now, before Textual takes the terminal.

    Parallel actors (``[learn] actors``, also a loaded table's) start processes
    from the training worker, and the first process start launches the tracker,
    handing it ``sys.stderr.fileno()``: under Textual that is its capture's -1,
    and the start fails (``bad value(s) in fds_to_keep``). Once running, it is reused."""
    try:
        from multiprocessing import resource_tracker

        resource_tracker.ensure_running()
    except (ImportError, OSError):  # no tracker on this platform: nothing to start
        pass


def run_replay(path: Path | str) -> int:
    """Open the replay screen on one file (validated first: errors are one line, no TUI)."""
    from uarm_tui.replay.format import load_replay

    replay = load_replay(path)
    ctx = DashboardContext(replay.scene, replay.learn, int(replay.header["seed"]), replay_dir=Path(path).parent)
    UarmApp(ctx, replay=replay).run()
    return 0
