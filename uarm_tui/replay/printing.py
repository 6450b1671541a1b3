"""``replay --print`` and ``replay --list``: rich renderings that work without a terminal.

The header panel says what the episode was (scene, agent, outcome), the table
says what each action did, and the drawing (the same one as the environment's
``ansi`` mode and the dashboard) shows where everything ended up.

Everything fits the width it is given (the terminal's; 80 columns when piped,
unless ``--width``): the steps are a table of one line per step where that fits,
else two lines per step, never a cell cut short. The one abbreviation, the
gripper's height level ``L1``, is explained once, below the steps.
"""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path
from typing import Any, Callable

from rich import box
from rich.console import Console, Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from uarm_tui.errors import UarmError
from uarm_tui.learn.episode import StepRecord
from uarm_tui.numbers import plural, signed, value, words
from uarm_tui.replay.format import Replay
from uarm_tui.replay.frames import snapshots
from uarm_tui.replay.schema import DRAWN
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import Lattice, SceneSnapshot, draw, glyphs
from uarm_tui.sim.interface import Outcome

WIDTH_WITHOUT_TERMINAL = 80  # columns when stdout is not a terminal (a pipe, a file), unless --width


def decimals(scene: SceneConfig) -> int:
    """Enough decimals to tell lattice points apart (2 for the default 0.02 m step)."""
    for d in range(2, 7):
        if abs(round(scene.step, d) - scene.step) < 1e-12:
            return d
    return 7


def fmt_point(p: tuple[float, ...] | None, places: int = 3, sep: str = ", ") -> str:
    return "-" if p is None else "(" + sep.join(f"{v:.{places}f}" for v in p) + ")"


def grip_state(step: StepRecord) -> str:
    return "holding" if step.holding else ("engaged" if step.engaged else "open")


OUTCOME_STYLE = {Outcome.SUCCESS: "bold green", Outcome.TRUNCATED: "bold yellow", Outcome.FAILURE: "bold red"}


def outcome_word(outcome: dict[str, Any]) -> tuple[Outcome, str]:
    """The outcome of a replay's header, and the word shown for it (a failure names its rule)."""
    o = Outcome.of(outcome["success"], outcome["truncated"])
    return o, (f"{o} ({words(outcome['rule_name'])})" if o is Outcome.FAILURE else str(o))


def outcome_text(outcome: dict[str, Any]) -> Text:
    o, word = outcome_word(outcome)
    t = Text(word, style=OUTCOME_STYLE[o])
    t.append(
        f"  return {signed(outcome['return'])}, {plural(outcome['actions'], 'action')}, "
        f"{outcome['explorations']:,} exploratory, last rule {outcome['rule']} ({words(outcome['rule_name'])})",
        style="default",
    )
    return t


def scene_lines(scene: SceneConfig, digest: str) -> list[str]:
    nx, ny, nz = Lattice(scene).shape
    (x0, x1), (y0, y1), (z0, z1) = scene.ranges()
    o, b = scene.object, scene.bin
    which = "the default scene, digest" if digest == SceneConfig().digest() else "digest"
    return [
        f"{which} {digest}; lattice {nx} x {ny} x {nz} points, step {scene.step:g} m, at most {scene.max_actions} actions",
        f"active space x {x0:+.2f}..{x1:+.2f}, y {y0:+.2f}..{y1:+.2f}, z {z0:.2f}..{z1:.2f} m; start {fmt_point(scene.start)}",
        f"object at ({o.x:+.2f}, {o.y:+.2f}), radius {o.radius:g}, height {o.height:g}; "
        f"bin at ({b.x:+.2f}, {b.y:+.2f}), {2 * b.half_width:g} x {2 * b.half_depth:g} x {b.height:g} m",
    ]


def uniform_layout_words(index: int, at: dict[str, Any]) -> str:
    """A uniform scene's start layout: ``drawn for this episode: object (-0.242, -0.126) ·
    bin (-0.306, -0.114)``, or ``check layout 3: ...`` (one of the scene's check sample)."""
    which = "drawn for this episode" if index == DRAWN else f"check layout {index}"
    return f"{which}: object {fmt_point(tuple(at['object']))} · bin {fmt_point(tuple(at['bin']))}"


def header_panel(replay: Replay) -> Panel:
    h = replay.header
    grid = Table.grid(padding=(0, 2))
    grid.add_column(style="bold")
    grid.add_column(overflow="fold")  # a long path folds onto the next line, never cut
    if h["greedy"]:
        episode = f"greedy test after {plural(h['episode'], 'training episode')}"
    else:
        episode = f"episode {h['episode']:,} (epsilon {value(round(h['epsilon'], 4))}, generator {h['rng']!r})"
    rows = [
        ("file", str(replay.path)),
        ("tag", h["tag"]),
        ("agent", f"{h['agent']}, seed {h['seed']}"),
        ("episode", episode),
        ("values", f"sha256 {h['table_checksum']}" if h["table_checksum"] else "none recorded"),  # a table's or a network's
        ("recorded", f"{h['created']} by uarm-tui {h['package_version']} (replay format {h['version']})"),
    ]
    for key, shown in rows:
        grid.add_row(Text(key), Text(str(shown)))
    for i, line in enumerate(scene_lines(replay.scene, h["scene_digest"])):
        grid.add_row(Text("scene" if i == 0 else ""), Text(line))
    if replay.scene.layout.uniform and h.get("layout_at") is not None:  # the scene's own positions say nothing here
        grid.add_row(Text("layout"), Text(uniform_layout_words(h["layout"], h["layout_at"])))
    grid.add_row(Text("outcome"), outcome_text(replay.outcome))
    return Panel(grid, title=Text(f"replay {replay.path.name}"), title_align="left")


STEP_COLUMNS = (("#", "right"), ("action", "left"), ("explored", "center"), ("reward", "right"),
                ("rule", "left"), ("gripper", "left"), ("object", "left"))  # fmt: skip


@dataclasses.dataclass(frozen=True)
class StepCells:
    """One step's cells, as words: the same text in the one-line and the two-line layout."""

    index: str
    action: str
    explored: bool
    reward: str
    reward_style: str
    rule: str
    gripper: str
    object: str


def step_cells(replay: Replay) -> list[StepCells]:
    lat = Lattice(replay.scene)
    places = decimals(replay.scene)
    return [
        StepCells(
            str(s.index), s.label, s.explored, signed(s.reward),
            "green" if s.reward > 0 else ("red" if s.reward < -1 else ""),
            f"{s.rule} {words(s.rule_name)}",
            f"{fmt_point(s.gripper, places, ' ')} L{lat.index_of(s.gripper[2], 2)} {grip_state(s)}",
            f"{words(s.object_status)} {fmt_point(s.object, places, ' ')}",
        )
        for s in replay.steps
    ]


def level_note(replay: Replay, explored_column: bool) -> Text:
    """The steps' one abbreviation explained, ``L1`` (the gripper's height level), and the columns' meaning."""
    step, z0 = replay.scene.step, replay.scene.ranges()[2][0]
    explored = "explored: the action was drawn at random (exploration); " if explored_column else ""
    return Text(
        f"L1, L2, ...: the gripper's height level on the lattice (L0 at z = {value(z0)} m, one level per "
        f"{value(step)} m); {explored}rule: the reward rule that decided the step (README, The rewards)",
        style="dim",
    )


def steps_table(replay: Replay) -> Table:
    """One line per step; no cell wraps (``steps_block`` falls back to two lines per step)."""
    t = Table(title=Text("steps"), title_justify="left", box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False, collapse_padding=True)
    for name, justify in STEP_COLUMNS:
        t.add_column(name, justify=justify, no_wrap=True)  # type: ignore[arg-type]
    for c in step_cells(replay):
        t.add_row(
            Text(c.index), Text(c.action), Text("yes", style="yellow") if c.explored else Text("no"),
            Text(c.reward, style=c.reward_style), Text(c.rule), Text(c.gripper), Text(c.object),
        )
    return t


def steps_lines(replay: Replay, width: int) -> Text:
    """Two lines per step, for a width the table does not fit: what the action did, then where things are."""
    cells = step_cells(replay)
    iw = max(len(c.index) for c in cells) + 1  # room for the * of an exploratory step
    aw = max(len(c.action) for c in cells)
    rw = max(max(len(c.reward) for c in cells), len("reward"))
    out = Text("steps (* after the number: the action was drawn at random, exploration)\n")
    out.append(f"{'#':>{iw}}  {'action':<{aw}}  {'reward':>{rw}}  rule\n", style="bold")
    for c in cells:
        out.append(f"{c.index + ('*' if c.explored else ''):>{iw}}  {c.action:<{aw}}  ")
        out.append(f"{c.reward:>{rw}}", style=c.reward_style or None)
        out.append(f"  {c.rule}\n")
        where = f"gripper {c.gripper}; object {c.object}"
        indent = " " * (iw + 2)
        if len(indent) + len(where) > width:  # a fine lattice's three decimals: one line each
            out.append(f"{indent}gripper {c.gripper}\n{indent}object {c.object}\n", style="dim")
        else:
            out.append(f"{indent}{where}\n", style="dim")
    out.rstrip()
    return out


def steps_block(replay: Replay, width: int) -> Group:
    """The steps at ``width`` columns: the table if every cell fits whole, else two lines per step; then the note."""
    table = steps_table(replay)
    body = fitted(table, width, lambda: steps_lines(replay, width))
    return Group(body, level_note(replay, explored_column=body is table))


PANEL_EDGES = 4  # a panel's border and padding, both sides


def drawing(scene: SceneConfig, snap: SceneSnapshot, title: str, width: int = WIDTH_WITHOUT_TERMINAL) -> Panel:
    """The drawing in a panel; its legend (the drawing's last line) wrapped between
    its items where it is wider than the panel, so no item is split (``·`` / ``point``)."""
    lines = draw(scene, snap)
    if lines and lines[-1] == glyphs.legend() and len(lines[-1]) > width - PANEL_EDGES:
        lines = lines[:-1] + legend_lines(glyphs.legend_items(), width - PANEL_EDGES)
    return Panel(Text("\n".join(lines)), title=Text(title), title_align="left", expand=False)


def legend_lines(items: list[str], width: int) -> list[str]:
    """``items`` two blanks apart, on as many lines of at most ``width`` as they need."""
    out = [""]
    for item in items:
        if out[-1] and len(out[-1]) + 2 + len(item) > width:
            out.append("")
        out[-1] += ("  " if out[-1] else "") + item
    return out


def render_replay(replay: Replay, frames: bool = False, width: int = WIDTH_WITHOUT_TERMINAL) -> Group:
    """Header, steps (fitted to ``width`` columns), then the final drawing (or every frame's)."""
    parts: list[Any] = [header_panel(replay), steps_block(replay, width)]
    snaps = snapshots(replay)
    if frames:
        parts.append(drawing(replay.scene, snaps[0], "start", width))
        for s, snap in zip(replay.steps, snaps[1:]):
            parts.append(drawing(replay.scene, snap, f"after step {s.index}: {s.label} ({signed(s.reward)}, {words(s.rule_name)})", width))
    else:
        last = replay.steps[-1]
        parts.append(drawing(replay.scene, snaps[-1], f"final state, after step {last.index}: {last.label}", width))
    return Group(*parts)


def listing_rows(entries: list[tuple[Path, dict[str, Any] | UarmError]]) -> list[tuple[Text, ...]]:
    """The cells of each valid replay: file, episode, tag, agent, outcome, return, actions, date."""
    rows = []
    for path, h in entries:
        if not isinstance(h, dict):
            continue
        o = h["outcome"]
        _, word = outcome_word(o)
        rows.append((
            Text(path.name), Text(f"{h['episode']:,}"), Text(h["tag"]), Text(h["agent"]),
            Text(word, style="green" if o["success"] else "red"), Text(signed(o["return"])), Text(f"{o['actions']:,}"),
            Text(str(h["created"]).replace("T", " ")[:16]),
        ))
    return rows


LISTING_COLUMNS = (("file", "left"), ("episode", "right"), ("tag", "left"), ("agent", "left"),
                   ("outcome", "left"), ("return", "right"), ("actions", "right"), ("date", "left"))  # fmt: skip


def listing_table(directory: Path, entries: list[tuple[Path, dict[str, Any] | UarmError]]) -> Table:
    t = Table(title=Text(f"replays in {directory}"), title_justify="left", box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False, collapse_padding=True)
    for name, justify in LISTING_COLUMNS:
        t.add_column(name, justify=justify, no_wrap=True)  # type: ignore[arg-type]
    for row in listing_rows(entries):
        t.add_row(*row)
    return t


def listing_lines(directory: Path, entries: list[tuple[Path, dict[str, Any] | UarmError]]) -> Text:
    """Two lines per replay, for a width the table does not fit: the file, then what it holds."""
    out = Text(f"replays in {directory}\n")
    for file, episode, tag, agent, outcome, ret, actions, date in listing_rows(entries):
        out.append(file)
        out.append(f"  {date.plain}\n  episode {episode.plain}, {tag.plain}, {agent.plain}: ")
        out.append(outcome)
        out.append(f", return {ret.plain} in {actions.plain} actions\n")
    out.rstrip()
    return out


def fitted(table: Table, width: int, fallback: Callable[[], Any]) -> Any:
    """``table`` if it fits ``width`` columns with no cell cut or wrapped, else ``fallback()``."""
    from rich.measure import Measurement

    probe = Console(width=10_000, file=io.StringIO())
    return table if Measurement.get(probe, probe.options, table).maximum <= width else fallback()


def listing(directory: Path, entries: list[tuple[Path, dict[str, Any] | UarmError]], width: int) -> Any:
    """``replay --list`` at ``width`` columns: the table, or two lines per replay."""
    return fitted(listing_table(directory, entries), width, lambda: listing_lines(directory, entries))


def make_console(width: int | None = None) -> Console:
    """A console for headless output: ``width`` columns if given, else the terminal's
    width, else (a pipe, a file) ``WIDTH_WITHOUT_TERMINAL``."""
    if width is not None:
        return Console(width=width)
    probe = Console()
    return probe if probe.is_terminal else Console(width=WIDTH_WITHOUT_TERMINAL)
