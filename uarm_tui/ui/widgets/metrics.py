"""The live numbers: episode, epsilon, totals, speed, the last episode, the stop state."""

from __future__ import annotations

import dataclasses

from uarm_tui.learn.trainer import Progress
from uarm_tui.ui.history import EpisodeHistory
from uarm_tui.ui.widgets.lines import Line, LinesWidget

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


def _n(v: int | None) -> str:
    return "-" if v is None else f"{v:,}"


def _row(label: str, *parts: tuple[str, str]) -> Line:
    line = Line(label.ljust(LABEL), "grey62")
    for text, style in parts:
        line.append(text, style)
    return line


def metrics_lines(m: MetricsState, h: EpisodeHistory, width: int) -> list[Line]:
    p = m.progress
    rate = f"{p.successes / p.episodes:.1%}" if p.episodes else "-"
    lines = [
        _row("state", (m.mode.upper(), "bold green" if m.mode == "running" else "bold yellow"), (f"  {m.pace}", "")),
        _row("episode", (f"{_n(p.episodes)} / {_n(m.max_episodes)}   ε {m.epsilon:.4f}", "")),
        _row("successes", (f"{_n(p.successes)} ({rate})   steps {_n(p.steps)}", "")),
        _row("first at", (f"success {_n(p.first_success)}   optimal {_n(p.first_optimal)}", "")),
    ]
    if m.rates is None:
        lines.append(_row("speed", ("- (paused)" if m.mode != "running" else "-", "")))
    else:
        eps, sps = m.rates
        lines.append(_row("speed", (f"{eps:,.0f} episodes/s  {sps:,.0f} steps/s", "")))
    if h.last is not None:
        s = h.last
        what = "success" if s.success else ("truncated" if s.truncated else "failure")
        lines.append(_row("last", (f"{s.episode}: {what} {s.reward:+g} in {s.actions} ({s.explorations} expl.)", "")))
    lines.append(_row("table", (m.table_name, ""), (f" {m.table_rows:,} states", "grey62"), (" unsaved" if m.unsaved else "", "bold yellow")))
    if m.stop_note:
        words, room = m.stop_note.split(), max(width - LABEL, 10)
        label, current = "note", ""
        for w in words:  # wrap the note under its label
            if current and len(current) + 1 + len(w) > room:
                lines.append(_row(label, (current, "italic")))
                label, current = "", w
            else:
                current = f"{current} {w}".strip()
        lines.append(_row(label, (current, "italic")))
    return lines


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
