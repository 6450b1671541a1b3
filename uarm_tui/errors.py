"""The one exception type a user ever sees: a one-line message and exit status 2."""

from __future__ import annotations

from pathlib import Path


class UarmError(Exception):
    """Bad input from the user (flag, config, file, directory).

    The CLI prints ``uarm-tui: error: <message>`` and exits with status 2,
    never a traceback. ``where`` names the file (or flag) at fault.
    """

    exit_code = 2

    def __init__(self, problem: str, where: str | Path | None = None) -> None:
        self.problem = _one_line(problem)
        self.where = None if where is None else _one_line(str(where))
        super().__init__(f"{self.where}: {self.problem}" if self.where else self.problem)


def _one_line(text: str) -> str:
    """File names and bad values may hold line breaks; the message must stay one line."""
    return text.replace("\r", "\\r").replace("\n", "\\n")


def install_hint(extra: str) -> str:
    """How to get an optional extra, for an installed package and for a checkout: a user
    who ran ``pip install .`` has no ``uarm-tui`` on an index to install from."""
    return f"pip install 'uarm-tui[{extra}]' (in a checkout: pip install '.[{extra}]')"
