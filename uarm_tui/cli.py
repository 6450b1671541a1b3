"""The ``uarm-tui`` command line: a thin dispatcher.

Each subcommand lives in a module of ``uarm_tui/commands/`` (``MODULES``) and exposes
``register(subparsers)``; modules import their heavy dependencies inside
``run`` so that ``uarm-tui --help`` answers at once and headless commands never
import textual.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from uarm_tui import __version__
from uarm_tui.errors import UarmError

COMMANDS = ("train", "test", "solve", "replay", "tui", "robot", "sweep", "compare")
# ``test`` lives in greedy_test.py, so that no tool or reader takes it for a test file.
MODULES = {name: name for name in COMMANDS} | {"test": "greedy_test"}


class OneLineParser(argparse.ArgumentParser):
    """Argument errors as one line and exit status 2, like every other bad input."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="uarm-tui",
        description="A simulated uArm learns to pick up a cylinder and drop it into a bin, "
        "by tabular Q-learning. With no command, opens the dashboard.",
    )
    parser.add_argument("--version", action="version", version=f"uarm-tui {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name in COMMANDS:
        importlib.import_module(f"uarm_tui.commands.{MODULES[name]}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not args_list or args_list[0].startswith("-") and args_list[0] not in ("-h", "--help", "--version"):
        args_list = ["tui", *args_list]  # no subcommand: the dashboard, with its flags
    args = parser.parse_args(args_list)
    try:
        return int(args.run(args) or 0)
    except UarmError as exc:
        print(f"uarm-tui: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("uarm-tui: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
