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
        self.problem = problem
        self.where = None if where is None else str(where)
        super().__init__(f"{self.where}: {problem}" if self.where else problem)
