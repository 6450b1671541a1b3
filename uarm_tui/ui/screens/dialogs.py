"""Small modal dialogs: confirm before losing learning, a yes/no choice, pick a
file or learners from a list, and the keys of a screen (``?``).

Their buttons stack one per line where the terminal is too narrow to set them
side by side (class ``-narrow``), so none is ever cut (``Cancel (esc)`` at 60x15).
"""

from __future__ import annotations

from pathlib import Path

from rich.text import Text
from textual import events, on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Button, Label, OptionList, Static
from textual.widgets.option_list import Option

from uarm_tui.learn.agents import raced_learners

SAVE, DISCARD, CANCEL = "save", "discard", "cancel"
HELP = Binding("question_mark", "app.help", "keys", tooltip="every key of this screen, with what it does")
NARROW_BELOW = 80  # columns: the buttons stack below this


class _Dialog(ModalScreen):
    """A dialog that takes the whole width of a narrow terminal, its buttons stacked."""

    @on(events.Resize)
    def _resized(self, event: events.Resize) -> None:
        self.set_class(event.size.width < NARROW_BELOW, "-narrow")


class ConfirmDiscard(_Dialog):
    """Asks what to do with unsaved learning: save first, discard it, or cancel."""

    BINDINGS = [
        Binding("s", "choose('save')", "save first"),
        Binding("d", "choose('discard')", "discard"),
        Binding("escape,c", "choose('cancel')", "cancel"),
    ]

    def __init__(self, question: str, discard_label: str = "Discard") -> None:
        super().__init__()
        self.question = question
        self.discard_label = discard_label

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label(self.question, id="question")
            with Horizontal(id="buttons"):
                yield Button("Save first (s)", id=SAVE, variant="primary")
                yield Button(f"{self.discard_label} (d)", id=DISCARD, variant="error")
                yield Button("Cancel (esc)", id=CANCEL)

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        self.dismiss(str(event.button.id))

    def action_choose(self, choice: str) -> None:
        self.dismiss(choice)


class Choice(_Dialog):
    """A yes/no question: ``yes_label`` (its key in brackets at the end, e.g. ``(o)``) or cancel."""

    BINDINGS = [Binding("escape,c", "choose(False)", "cancel")]

    def __init__(self, question: str, yes_label: str) -> None:
        super().__init__()
        self.question = question
        self.yes_label = yes_label
        self.yes_key = yes_label.rsplit("(", 1)[-1].rstrip(")") if yes_label.endswith(")") else ""

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label(self.question, id="question")
            with Horizontal(id="buttons"):
                yield Button(self.yes_label, id="yes", variant="primary")
                yield Button("Cancel (esc)", id="no")

    @on(events.Key)
    def _key(self, event: events.Key) -> None:
        if self.yes_key and event.key == self.yes_key:
            event.stop()
            self.dismiss(True)

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_choose(self, yes: bool) -> None:
        self.dismiss(yes)


class FilePicker(_Dialog):
    """A list of files with one line about each; enter opens, escape cancels."""

    BINDINGS = [Binding("escape", "cancel", "cancel")]

    def __init__(self, title: str, entries: list[tuple[Path, str]], empty: str) -> None:
        super().__init__()
        self.title_text = title
        self.entries = entries
        self.empty = empty

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label(self.title_text, id="question")
            if self.entries:
                yield OptionList(*(Option(f"{p.name}  [dim]{about}[/dim]", id=str(i)) for i, (p, about) in enumerate(self.entries)), id="files")
            else:
                yield Label(self.empty, id="empty")
            yield Label("enter: open   escape: cancel", classes="hint")

    @on(OptionList.OptionSelected)
    def _selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(self.entries[int(event.option.id or 0)][0])

    def action_cancel(self) -> None:
        self.dismiss(None)


class LearnerPicker(_Dialog):
    """The learners offered (``DashboardContext.learners``), each one that needs
    another view of the scene saying which (``notes``); enter picks one, escape cancels."""

    BINDINGS = [Binding("escape", "cancel", "cancel")]

    def __init__(self, current: str, agents: tuple[str, ...], notes: dict[str, str] | None = None) -> None:
        super().__init__()
        self.current = current
        self.agents = agents
        self.notes = notes or {}

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label("Train with which learner? (a new learner starts an empty table)", id="question")
            options = [Option(name + ("  [dim](now)[/dim]" if name == self.current else "")
                              + (f"  [dim]({self.notes[name]})[/dim]" if name in self.notes else ""), id=name) for name in self.agents]
            yield OptionList(*options, id="learners")
            yield Label("enter: choose   escape: cancel", classes="hint")

    def on_mount(self) -> None:
        self.query_one(OptionList).highlighted = self.agents.index(self.current) if self.current in self.agents else 0

    @on(OptionList.OptionSelected)
    def _selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(event.option.id)

    def action_cancel(self) -> None:
        self.dismiss(None)


RACE_SIZES = (2, 4)  # at least, at most


TICKED, UNTICKED = "[x]", "[ ]"  # in words, not by colour alone


class RacePicker(_Dialog):
    """Tick 2 to 4 of the learners that read the scene's observation (space), enter
    starts the race, escape cancels."""

    BINDINGS = [
        Binding("escape", "cancel", "cancel"),
        Binding("enter", "start", "start", priority=True),
        Binding("space", "tick", "tick", priority=True),
    ]

    def __init__(self, agents: tuple[str, ...]) -> None:
        super().__init__()
        self.names = tuple(agents)
        raced = raced_learners()  # ticked at first, of those the scene allows
        self.ticked = {name: name in raced for name in self.names}

    def compose(self) -> ComposeResult:
        lo, hi = RACE_SIZES
        with Vertical(id="dialog"):
            yield Label(f"Race which learners? Tick {lo} to {hi} (space), then enter.", id="question")
            yield OptionList(*(Option(self._prompt(name), id=name) for name in self.names), id="racers")
            yield Label("", id="race-problem")
            yield Label(Text(f"space: tick {TICKED} / untick {UNTICKED}   enter: start   esc: cancel"), classes="hint")

    def _prompt(self, name: str) -> Text:
        return Text(f"{TICKED if self.ticked[name] else UNTICKED} {name}", style="bold" if self.ticked[name] else "")

    def chosen(self) -> list[str]:
        return [name for name in self.names if self.ticked[name]]

    def action_tick(self) -> None:
        options = self.query_one(OptionList)
        k = options.highlighted
        if k is None:
            return
        name = self.names[k]
        self.ticked[name] = not self.ticked[name]
        options.replace_option_prompt_at_index(k, self._prompt(name))

    def action_start(self) -> None:
        lo, hi = RACE_SIZES
        names = self.chosen()
        if not lo <= len(names) <= hi:
            self.query_one("#race-problem", Label).update(f"tick {lo} to {hi} learners ({len(names)} ticked)")
            return
        self.dismiss(names)

    def action_cancel(self) -> None:
        self.dismiss(None)


class HelpScreen(_Dialog):
    """``?``: every key of the screen it was opened on, with what it does."""

    BINDINGS = [Binding("escape,question_mark,q", "close", "close")]

    def __init__(self, title: str, keys: list[tuple[str, str]]) -> None:
        super().__init__()
        self.title_text = title
        self.keys = keys

    def compose(self) -> ComposeResult:
        from rich.table import Table

        grid = Table.grid(padding=(0, 2))
        grid.add_column(justify="right", style="bold", no_wrap=True)
        grid.add_column()
        for key, what in self.keys:
            grid.add_row(Text(key), Text(what))
        with Vertical(id="dialog"):
            yield Label(self.title_text, id="question")
            with VerticalScroll(id="help-keys"):
                yield Static(grid, id="help-text")
            yield Label(CLOSE_HINT, classes="hint", id="help-hint")

    def on_mount(self) -> None:
        scroller = self.query_one("#help-keys", VerticalScroll)
        self.watch(scroller, "scroll_y", lambda _: self._hint(), init=False)
        self.watch(scroller, "virtual_size", lambda _: self.call_after_refresh(self._hint))
        self.call_after_refresh(self._hint)

    @on(events.Resize)
    def _resized_hint(self, event: events.Resize) -> None:
        self.call_after_refresh(self._hint)

    def _hint(self) -> None:
        """Where the list does not fit (80x24), say that more keys lie below (or above)."""
        self.query_one("#help-hint", Label).update(scroll_hint(self.query_one("#help-keys", VerticalScroll)))

    def action_close(self) -> None:
        self.dismiss(None)


CLOSE_HINT = "escape or ?: close"


def scroll_hint(scroller) -> str:
    """``↓ more keys below (arrows scroll) · escape or ?: close`` while some are out of sight."""
    y, end = round(scroller.scroll_y), round(scroller.max_scroll_y)
    if end <= 0:
        return CLOSE_HINT
    where = "↓ more keys below" if y < end else "↑ more keys above"
    if 0 < y < end:
        where = "↑↓ more keys above and below"
    return f"{where} (arrows scroll) · {CLOSE_HINT}"
