"""Small modal dialogs: confirm before losing learning, and pick a file from a list."""

from __future__ import annotations

from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Label, OptionList
from textual.widgets.option_list import Option

SAVE, DISCARD, CANCEL = "save", "discard", "cancel"


class ConfirmDiscard(ModalScreen[str]):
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

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(str(event.button.id))

    def action_choose(self, choice: str) -> None:
        self.dismiss(choice)


class FilePicker(ModalScreen[Path | None]):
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

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(self.entries[int(event.option.id or 0)][0])

    def action_cancel(self) -> None:
        self.dismiss(None)


class LearnerPicker(ModalScreen[str | None]):
    """The learners that read the scene's observation (``learn.config.agents_for``);
    enter picks one, escape cancels."""

    BINDINGS = [Binding("escape", "cancel", "cancel")]

    def __init__(self, current: str, agents: tuple[str, ...]) -> None:
        super().__init__()
        self.current = current
        self.agents = agents

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label("Train with which learner? (a new learner starts an empty table)", id="question")
            options = [Option(name + ("  [dim](now)[/dim]" if name == self.current else ""), id=name) for name in self.agents]
            yield OptionList(*options, id="learners")
            yield Label("enter: choose   escape: cancel", classes="hint")

    def on_mount(self) -> None:
        self.query_one(OptionList).highlighted = self.agents.index(self.current) if self.current in self.agents else 0

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(event.option.id)

    def action_cancel(self) -> None:
        self.dismiss(None)


RACE_DEFAULT = ("qlearning", "sarsa", "dyna-q", "linear-q", "dqn")  # ticked at first, of those the scene allows
RACE_SIZES = (2, 4)  # at least, at most


class RacePicker(ModalScreen["list[str] | None"]):
    """Tick 2 to 4 of the learners that read the scene's observation (space), enter
    starts the race, escape cancels."""

    BINDINGS = [Binding("escape", "cancel", "cancel"), Binding("enter", "start", "start", priority=True)]

    def __init__(self, agents: tuple[str, ...]) -> None:
        super().__init__()
        self.agents = agents

    def compose(self) -> ComposeResult:
        from textual.widgets import SelectionList

        lo, hi = RACE_SIZES
        with Vertical(id="dialog"):
            yield Label(f"Race which learners? Tick {lo} to {hi} (space), then enter.", id="question")
            yield SelectionList[str](*((name, name, name in RACE_DEFAULT) for name in self.agents), id="racers")
            yield Label("", id="race-problem")
            yield Label("space: tick   enter: start   escape: cancel", classes="hint")

    def chosen(self) -> list[str]:
        from textual.widgets import SelectionList

        return list(self.query_one(SelectionList).selected)

    def action_start(self) -> None:
        lo, hi = RACE_SIZES
        names = [a for a in self.agents if a in self.chosen()]
        if not lo <= len(names) <= hi:
            self.query_one("#race-problem", Label).update(f"tick {lo} to {hi} learners ({len(names)} ticked)")
            return
        self.dismiss(names)

    def action_cancel(self) -> None:
        self.dismiss(None)
