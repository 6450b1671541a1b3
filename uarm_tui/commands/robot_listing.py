"""``uarm-tui robot``'s listing: the program line by line in both frames, then its reach margins and notes."""

from __future__ import annotations

import sys
from typing import Any

from uarm_tui.commands.robot_episode import Episode
from uarm_tui.width import columns, say


def _point(p: Any, digits: int) -> str:
    return "(" + ", ".join(f"{v:.{digits}f}" for v in p) + ")"


def print_listing(program: Any, episode: Episode, cfg: Any, notes: list[str], park_note: str) -> None:
    """The program with, per line, its step, action and target in both frames; then the reach margins."""
    from uarm_tui.robot.gcode import START_POSE, mm
    from uarm_tui.robot.reach import LEVEL_TOLERANCE, joint_path_deviation, margin_of, sent_point, slack

    say(f"{episode.source}: {episode.summary}")
    say(
        f"frame: arm base at ({cfg.base_x:.3f}, {cfg.base_y:.3f}) m facing {cfg.rotation:g}°, "
        f"tool offset {cfg.tool_offset:g} mm, feed F{mm(cfg.feed_rate)} (joint-space rate), firmware {cfg.firmware}"
    )
    rows = [("line", "step", "action", "scene (m)", "arm (mm)", "G-code")]
    for i, line in enumerate(program.lines, start=1):
        scene = "" if line.scene is None else _point(line.scene, 3)
        arm = "" if line.arm is None else _point(line.arm, 1)
        rows.append((str(i), str(line.step), line.what, scene, arm, line.text))
    for text in _listing_lines(rows, columns(sys.stdout)):
        print(text)
    moves = program.moves()
    closest = min(moves, key=lambda m: slack(sent_point(m.arm), cfg))
    releases = "every firmware 4.1 to 4.10" if cfg.firmware == "any" else f"firmware {cfg.firmware}"
    say(
        f"reach: all {len(moves)} G0 targets, as sent, inside the Swift Pro's joint limits ({releases}) with at least "
        f"{margin_of(cfg):g}° to spare (closest: {slack(sent_point(closest.arm), cfg):.1f}°, step {closest.step}), "
        f"neither arm within {LEVEL_TOLERANCE:g}° of level"
    )
    if len(moves) > 1:
        worst = max(joint_path_deviation(a.arm, b.arm, cfg) for a, b in zip(moves, moves[1:]))
        say(f"paths: G0 turns the joints together, so a move strays up to {worst:.1f} mm from the simulator's straight line")
    for note in notes:
        say(f"lift: {note}")
    say(f"carry: every carried move keeps the object at least {cfg.clearance:g} mm clear of the bin's walls")
    first = next(i for i, line in enumerate(program.lines, start=1) if line.what == START_POSE)
    say(
        f"start: when sending, the arm's pose is asked first (P2220); line {first}'s single G0 then becomes a straight "
        "rise to (at least) the start pose's height, a level crossing and a straight descent"
    )
    say(f"park: {park_note}")
    if not episode.success:
        say("note: this episode did not succeed in the simulator; the arm would repeat its mistake")
    say("nothing sent: --gcode prints only the program, --port DEVICE sends it")


def _listing_lines(rows: list[tuple[str, ...]], width: int | None) -> list[str]:
    """The listing's columns, side by side; where that is wider than ``width`` (a terminal
    of 80 columns), each line's two frames go on a line of their own below it, so no cell is cut."""
    def lay(table: list[tuple[str, ...]]) -> list[str]:
        widths = [max(len(r[c]) for r in table) for c in range(len(table[0]))]
        return ["  ".join(cell.rjust(w) if c < 2 else cell.ljust(w) for c, (cell, w) in enumerate(zip(r, widths))).rstrip()
                for r in table]

    wide = lay(rows)
    if width is None or max(map(len, wide)) <= width:
        return wide
    narrow = lay([(r[0], r[1], r[2], r[5]) for r in rows])
    indent = " " * (len(rows[0][0]) + 2)  # under the step column
    out = []
    if max(map(len, narrow)) > width:  # narrower still: the G-code joins the frames on the line below
        for r, text in zip(rows, lay([(r[0], r[1], r[2]) for r in rows])):
            out.append(text)
            below = ", ".join(c for c in (r[5], r[3], r[4]) if c)
            out.append(f"{indent}{'G-code, scene (m), arm (mm)' if r is rows[0] else below}")
        return out
    for r, text in zip(rows, narrow):
        out.append(text)
        if r is rows[0]:
            out.append(f"{indent}scene (m), arm (mm)")
        elif r[3] or r[4]:
            out.append(f"{indent}{r[3]}, {r[4]}")
    return out
