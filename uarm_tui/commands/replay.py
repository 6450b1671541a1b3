"""``uarm-tui replay``: open, print, verify or list recorded episodes.

``replay PATH`` opens the dashboard's replay stepper on a terminal (and prints
headless otherwise, or while the dashboard is not installed); ``--print`` and
``--frames`` render with rich; ``--verify`` re-runs the episode in a fresh
simulator (exit 1 on the first difference); ``--list [DIR]`` lists a directory.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uarm_tui.commands.common import number_type
from uarm_tui.settings import Range
from uarm_tui.width import say

DEFAULT_DIR = "replays"
WIDTH_RANGE = Range(40, 1_000)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay",
        help="open, print, verify or list recorded episodes",
        description="Open, print, verify or list recorded episodes (JSON Lines replay files).",
    )
    p.add_argument("path", nargs="?", type=Path, metavar="PATH", help="a replay file (.jsonl)")
    p.add_argument("--print", dest="print_", action="store_true", help="render the episode as text (header, steps, final state)")
    p.add_argument("--frames", action="store_true", help="with --print: draw the state after every step (implies --print)")
    p.add_argument(
        "--verify",
        action="store_true",
        help="re-run the actions in a fresh simulator; exit 1 on the first difference, naming the step",
    )
    p.add_argument(
        "--list",
        nargs="?",
        const=DEFAULT_DIR,
        default=None,
        type=Path,
        metavar="DIR",
        help=f"list the replays in DIR (default {DEFAULT_DIR}/)",
    )
    p.add_argument(
        "--width", type=number_type("--width", WIDTH_RANGE, True), metavar="N",
        help=f"with --print or --list: columns to fit (default the terminal's width, or 80 when piped); in {WIDTH_RANGE}",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from uarm_tui.errors import UarmError

    if args.list is not None:
        if args.path is not None or args.print_ or args.frames or args.verify:
            raise UarmError("--list takes only a directory; give either PATH or --list [DIR]", "replay")
        return _list(args.list, args.width)
    if args.path is None:
        raise UarmError("give a replay file PATH, or --list [DIR]", "replay")

    from uarm_tui.commands.common import not_terminals
    from uarm_tui.replay.format import load_replay

    replay = load_replay(args.path)  # every mode refuses a bad file first, in one line
    printing = args.print_ or args.frames
    if not printing and not args.verify and not not_terminals():  # the stepper needs a whole terminal
        try:
            from uarm_tui.ui.app import run_replay
        except ImportError:
            pass  # no dashboard yet: print instead
        else:
            return int(run_replay(args.path) or 0)
    if printing or not args.verify:
        from uarm_tui.replay.printing import make_console, render_replay

        console = make_console(args.width)
        console.print(render_replay(replay, frames=args.frames, width=console.width))
    if args.verify:
        from uarm_tui.replay.verify import verify_replay

        result = verify_replay(replay)
        say(result.summary())
        return 0 if result.ok else 1
    return 0


def _list(directory: Path, width: int | None = None) -> int:
    from uarm_tui.replay.listing import scan_replays
    from uarm_tui.replay.printing import listing, make_console

    entries = scan_replays(directory)
    console = make_console(width)
    if not entries:
        console.print(f"no replays in {directory}", markup=False, highlight=False, soft_wrap=True)  # a path is never broken
        return 0
    if any(isinstance(h, dict) for _, h in entries):
        console.print(listing(directory, entries, console.width))
    for _, h in entries:
        if not isinstance(h, dict):
            console.print(f"invalid: {h}", markup=False, highlight=False, style="yellow", soft_wrap=True)
    return 0
