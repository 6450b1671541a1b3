"""``uarm-tui tui`` (and bare ``uarm-tui``): the Textual dashboard.

Every flag, the config file and the table are validated here, before Textual
takes over the terminal, so a mistake is a one-line error and exit status 2
rather than a screen that flashes and vanishes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from uarm_tui.commands.common import add_config, add_seed


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tui",
        help="the dashboard: watch the arm learn, read its Q-table, step through replays (default command)",
        description="Open the dashboard on the default scene with an empty table, or on the scene of --config "
        "and the table of --table (training continues it). Keys are listed in the footer and in the "
        "command palette (ctrl+p).",
    )
    add_config(p)
    p.add_argument("--table", type=Path, metavar="PATH", help="a saved table (.npz) to show and continue training")
    add_seed(p, "run seed for a new table (default 0, or the table's)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from uarm_tui.commands.common import resolve_run

    settings = resolve_run(args)
    _check_terminal()

    from uarm_tui.ui.app import run_dashboard

    return run_dashboard(settings.scene, settings.learn, args.table, settings.seed, loaded=settings.loaded)


def _check_terminal() -> None:
    import sys

    from uarm_tui.errors import UarmError

    if not (sys.stdin.isatty() and sys.stdout.isatty()):
        raise UarmError("the dashboard needs a terminal (stdin and stdout); use train/test/replay --print for scripts")
