"""The live numbers: episode, epsilon, totals, speed, the last episode, the actors, the stop state."""

from __future__ import annotations

import dataclasses

from uarm_tui.learn.run_state import Progress
from uarm_tui.ui.models.history import EpisodeHistory
from uarm_tui.sim.interface import Outcome
from uarm_tui.numbers import count, per_second, plural, signed
from uarm_tui.ui.widgets.lines import Line, LinesWidget, Phrase, wrap

LABEL = 10


@dataclasses.dataclass(frozen=True)
class MetricsState:
    progress: Progress
    epsilon: float
    max_episodes: int
    table_rows: int
    mode: str  # "running" / "paused"
    pace: str  # "full speed" / "animated, 0.4 s per move"
    rates: tuple[float, float] | None  # shown only while running (snapshots stay deterministic)
    table_name: str
    unsaved: bool
    stop_note: str
    actors: tuple[int, ...] = ()  # parallel actors: episodes each contributed to this run (empty: serial)
    rows_noun: str = "state"  # what table_rows counts: a continuous scene's network counts views from the gripper


def _row(label: str, width: int, *phrases: Phrase) -> list[Line]:
    """A labelled row, wrapped under its label when the phrases do not fit."""
    return wrap(list(phrases), width, sep="   ", first=Line(label.ljust(LABEL), "grey62"), indent=" " * LABEL)


def metrics_lines(m: MetricsState, h: EpisodeHistory, width: int) -> list[Line]:
    p = m.progress
    rate = f"{p.successes / p.episodes:.1%}" if p.episodes else "-"
    lines = _row("state", width, (m.mode.upper(), "bold green" if m.mode == "running" else "bold yellow"), (m.pace, ""))
    lines += _row("episode", width, (f"{count(p.episodes)} / {count(m.max_episodes)}", ""), (f"ε {m.epsilon:.4f}", ""))
    lines += _row("successes", width, (f"{count(p.successes)} ({rate})", ""), (f"steps {count(p.steps)}", ""))
    lines += _row("first at", width, (f"success {count(p.first_success)}", ""), (f"optimal {count(p.first_optimal)}", ""))
    if m.rates is not None:  # only while running: a paused screen says PAUSED above
        eps, sps = m.rates
        lines += _row("speed", width, (per_second(eps, "episode"), ""), (per_second(sps, "step"), ""))
    if h.last is not None:
        s = h.last
        what = Outcome.of(s.success, s.truncated)
        lines += _row("last", width, (f"{count(s.episode)}: {what} {signed(s.reward)} in {count(s.actions)}", ""), (f"({count(s.explorations)} explored)", "grey62"))
    if m.actors:
        lines += actor_row(m.actors, h.last.actor if h.last is not None else None, width)
    if m.unsaved:
        saved = ("unsaved", "bold yellow")
    else:  # a table nothing has been learnt into yet has nothing to save, and was never saved
        saved = ("nothing learnt yet", "grey62") if m.table_rows == 0 and p.episodes == 0 else ("saved", "grey62")
    lines += _row("table", width, (m.table_name, ""), (plural(m.table_rows, m.rows_noun), "grey62"), saved)
    if m.stop_note:
        lines += _row("note", width, (m.stop_note, "italic"))
    return lines


def actor_row(counts: tuple[int, ...], last: int | None, width: int) -> list[Line]:
    """``actors    2: 1,204 + 1,198 episodes   last by actor 1`` (the applied episodes of this run)."""
    played = (f"{len(counts)}: {' + '.join(count(c) for c in counts)} episodes", "")
    by = (f"last by actor {last}", "grey62") if last is not None else ("none applied yet", "grey62")
    return _row("actors", width, played, by)


class MetricsPanel(LinesWidget):

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.state: MetricsState | None = None
        self.history: EpisodeHistory | None = None

    def show(self, m: MetricsState, h: EpisodeHistory) -> None:
        before = len(self._lines)
        self.state, self.history = m, h
        self.redraw()
        if len(self.current_lines()) != before:
            self.refresh(layout=True)  # a line more or less: the panel's height changes

    def build(self, width: int, height: int) -> list[Line]:
        if self.state is None or self.history is None:
            return [Line("")]
        return metrics_lines(self.state, self.history, width)

    def get_content_height(self, container, viewport, width: int) -> int:
        return len(self.build(width, 0))
