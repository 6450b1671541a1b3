"""The ``uarm-tui`` command line: a thin dispatcher.

Each subcommand lives in a module of ``uarm_tui/commands/`` (``MODULES``) and exposes
``register(subparsers)``; modules import their heavy dependencies inside
``run`` so that ``uarm-tui --help`` answers at once and headless commands never
import textual.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from typing import Any, Sequence

from uarm_tui import __version__
from uarm_tui.errors import UarmError
from uarm_tui.faults import pause_at_start
from uarm_tui.width import columns, say, wrap

COMMANDS = ("train", "test", "solve", "replay", "tui", "robot", "sweep", "compare")
# ``test`` lives in greedy_test.py, so that no tool or reader takes it for a test file.
MODULES = {name: name for name in COMMANDS} | {"test": "greedy_test"}


INVALID_CHOICE = re.compile(r"invalid choice: '(?P<got>[^']*)' \(choose from (?P<known>.*)\)")


class Formatter(argparse.HelpFormatter):
    """Help folded at spaces only: a flag or a learner's name (``prioritized-sweeping``) is
    never broken at one of its hyphens, as argparse's own folding does."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        import textwrap

        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False, break_long_words=False)

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        import textwrap

        return textwrap.fill(" ".join(text.split()), width, initial_indent=indent, subsequent_indent=indent,
                             break_on_hyphens=False, break_long_words=False)


class OneLineParser(argparse.ArgumentParser):
    """Argument errors as one line and exit status 2, like every other bad input;
    a mistyped choice gets the closest one suggested."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        m = INVALID_CHOICE.search(message)
        if m:
            known = [k.strip().strip("'") for k in m["known"].split(",")]
            message += did_you_mean(m["got"], known)
        self.exit(2, wrap(f"{self.prog}: error: {message}", columns(sys.stderr)) + "\n")


def did_you_mean(got: str, known: Sequence[str]) -> str:
    """``; did you mean --seed?`` for the closest of ``known`` (difflib), or nothing."""
    import difflib  # only on an error: --help stays fast

    close = difflib.get_close_matches(got, known, n=1, cutoff=0.6)
    return f"; did you mean {close[0]}?" if close else ""


def unknown_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace, extra: list[str]) -> str:
    """The one-line message for arguments no parser took: the first unknown flag, with the
    closest flag of its command (``--sed`` -> ``--seed``), else the stray values."""
    command = getattr(args, "command", None)
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    target = sub.choices[command] if sub is not None and command in sub.choices else parser
    flags = [o for a in target._actions for o in a.option_strings if o.startswith("--")]
    unknown = next((x.split("=", 1)[0] for x in extra if x.startswith("-")), None)
    if unknown is None:
        return f"{target.prog}: error: unexpected argument{'s' if len(extra) > 1 else ''}: {' '.join(extra)}"
    return (f"{target.prog}: error: unknown flag {unknown}{did_you_mean(unknown, flags)} "
            f"({target.prog} --help lists them)")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="uarm-tui",
        description="A simulated uArm learns to pick up a cylinder and drop it into a bin, "
        "by reinforcement learning: a Q-table (Q-learning, SARSA, Dyna-Q, ...) or a linear or deep Q-network "
        "(--agent). With no command, opens the dashboard.",
    )
    parser.add_argument("--version", action="version", version=f"uarm-tui {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    pause_at_start()
    for name in COMMANDS:
        importlib.import_module(f"uarm_tui.commands.{MODULES[name]}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; Ctrl-C at any moment, even while the parser is still being
    built, ends it with one line and exit status 130."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("uarm-tui: interrupted", file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not args_list or args_list[0].startswith("-") and args_list[0] not in ("-h", "--help", "--version"):
        args_list = ["tui", *args_list]  # no subcommand: the dashboard, with its flags
    args, extra = parser.parse_known_args(args_list)
    if extra:
        parser.exit(2, wrap(unknown_arguments(parser, args, extra), columns(sys.stderr)) + "\n")
    try:
        return int(args.run(args) or 0)
    except UarmError as exc:
        say(f"uarm-tui: error: {exc}", sys.stderr)
        return exc.exit_code
    except BrokenPipeError:
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
