"""``replay --print`` and ``replay --list``: rich renderings that work without a terminal.

The header panel says what the episode was (scene, agent, outcome), the table
says what each action did, and the drawing (the same one as the environment's
``ansi`` mode and the dashboard) shows where everything ended up.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich import box
from rich.console import Console, Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from uarm_tui.errors import UarmError
from uarm_tui.learn.episode import StepRecord
from uarm_tui.replay.format import Replay
from uarm_tui.replay.frames import snapshots
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import Lattice, SceneSnapshot, draw
from uarm_tui.sim.interface import Outcome

WIDTH_WITHOUT_TERMINAL = 160  # wide enough that no cell of the steps or listing table wraps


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
    return o, (f"{o} ({outcome['rule_name']})" if o is Outcome.FAILURE else str(o))


def outcome_text(outcome: dict[str, Any]) -> Text:
    o, word = outcome_word(outcome)
    t = Text(word, style=OUTCOME_STYLE[o])
    t.append(
        f"  return {outcome['return']:+g}, {outcome['actions']} actions, "
        f"{outcome['explorations']} exploratory, last rule {outcome['rule']} {outcome['rule_name']}",
        style="default",
    )
    return t


def scene_lines(scene: SceneConfig, digest: str) -> list[str]:
    nx, ny, nz = Lattice(scene).shape
    (x0, x1), (y0, y1), (z0, z1) = scene.ranges()
    o, b = scene.object, scene.bin
    return [
        f"digest {digest}; lattice {nx} x {ny} x {nz} points, step {scene.step:g} m, at most {scene.max_actions} actions",
        f"active space x {x0:+.2f}..{x1:+.2f}, y {y0:+.2f}..{y1:+.2f}, z {z0:.2f}..{z1:.2f} m; start {fmt_point(scene.start)}",
        f"object at ({o.x:+.2f}, {o.y:+.2f}), radius {o.radius:g}, height {o.height:g}; "
        f"bin at ({b.x:+.2f}, {b.y:+.2f}), {2 * b.half_width:g} x {2 * b.half_depth:g} x {b.height:g} m",
    ]


def header_panel(replay: Replay) -> Panel:
    h = replay.header
    grid = Table.grid(padding=(0, 2))
    grid.add_column(style="bold")
    grid.add_column()
    if h["greedy"]:
        episode = f"greedy test after {h['episode']} training episodes"
    else:
        episode = f"episode {h['episode']} (epsilon {h['epsilon']:.4g}, generator {h['rng']!r})"
    rows = [
        ("file", str(replay.path)),
        ("tag", h["tag"]),
        ("agent", f"{h['agent']}, seed {h['seed']}"),
        ("episode", episode),
        ("table", h["table_checksum"] or "none recorded"),
        ("recorded", f"{h['created']} by uarm-tui {h['package_version']} (replay format {h['version']})"),
    ]
    for key, value in rows:
        grid.add_row(Text(key), Text(str(value)))
    for i, line in enumerate(scene_lines(replay.scene, h["scene_digest"])):
        grid.add_row(Text("scene" if i == 0 else ""), Text(line))
    grid.add_row(Text("outcome"), outcome_text(replay.outcome))
    return Panel(grid, title=Text(f"replay {replay.path.name}"), title_align="left")


def steps_table(replay: Replay) -> Table:
    lat = Lattice(replay.scene)
    places = decimals(replay.scene)
    t = Table(title=Text("steps"), title_justify="left", box=box.SIMPLE_HEAD, padding=(0, 1), show_edge=False)
    for name, justify in (("#", "right"), ("action", "left"), ("explored", "center"), ("reward", "right"),
                          ("rule", "left"), ("gripper", "left"), ("object", "left")):  # fmt: skip
        # the action label stays whole; the rest may wrap at spaces on a narrow terminal
        t.add_column(name, justify=justify, no_wrap=name in ("#", "action", "explored", "reward"))  # type: ignore[arg-type]
    for s in replay.steps:
        level = lat.index_of(s.gripper[2], 2)
        reward_style = "green" if s.reward > 0 else ("red" if s.reward < -1 else "")
        t.add_row(
            Text(str(s.index)),
            Text(s.label),
            Text("yes", style="yellow") if s.explored else Text("no"),
            Text(f"{s.reward:+g}", style=reward_style),
            Text(f"{s.rule} {s.rule_name}"),
            Text(f"{fmt_point(s.gripper, places, ' ')} L{level} {grip_state(s)}"),
            Text(f"{s.object_status} {fmt_point(s.object, places, ' ')}"),
        )
    return t


def drawing(scene: SceneConfig, snap: SceneSnapshot, title: str) -> Panel:
    return Panel(Text("\n".join(draw(scene, snap))), title=Text(title), title_align="left", expand=False)


def render_replay(replay: Replay, frames: bool = False) -> Group:
    """Header, steps table, then the final drawing (or every frame's)."""
    parts: list[Any] = [header_panel(replay), steps_table(replay)]
    snaps = snapshots(replay)
    if frames:
        parts.append(drawing(replay.scene, snaps[0], "start"))
        for s, snap in zip(replay.steps, snaps[1:]):
            parts.append(drawing(replay.scene, snap, f"after step {s.index}: {s.label} ({s.reward:+g}, {s.rule_name})"))
    else:
        last = replay.steps[-1]
        parts.append(drawing(replay.scene, snaps[-1], f"final state, after step {last.index}: {last.label}"))
    return Group(*parts)


def listing_table(directory: Path, entries: list[tuple[Path, dict[str, Any] | UarmError]]) -> Table:
    t = Table(title=Text(f"replays in {directory}"), title_justify="left")
    for name, justify in (("file", "left"), ("episode", "right"), ("tag", "left"), ("agent", "left"),
                          ("outcome", "left"), ("return", "right"), ("actions", "right"), ("date", "left")):  # fmt: skip
        t.add_column(name, justify=justify, no_wrap=name != "file")  # type: ignore[arg-type]
    for path, h in entries:
        if not isinstance(h, dict):
            continue
        o = h["outcome"]
        _, word = outcome_word(o)
        t.add_row(
            Text(path.name),
            Text(f"{h['episode']:,}"),
            Text(h["tag"]),
            Text(h["agent"]),
            Text(word, style="green" if o["success"] else "red"),
            Text(f"{o['return']:+g}"),
            Text(str(o["actions"])),
            Text(str(h["created"]).replace("T", " ")[:16]),
        )
    return t


def make_console() -> Console:
    """A console for headless output: full width on a terminal, wide enough otherwise."""
    probe = Console()
    return probe if probe.is_terminal else Console(width=max(WIDTH_WITHOUT_TERMINAL, probe.width))
