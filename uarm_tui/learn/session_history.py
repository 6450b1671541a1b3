"""The episode CSV and run log of a long-lived session (the dashboard), saved with each table.

A headless run streams its CSV and log straight to the files it will commit.
A dashboard session instead trains on and on and saves whenever asked, each
time under a new name, so it keeps both in *anonymous* temporary files
(``tempfile.TemporaryFile``: deleted by the system when the process ends, never
visible in any directory, never left behind) and, at each save, writes the rows
up to the saved table's episode count next to the table, together with it:
CSV, log, then the table, as ``train`` commits them. Memory stays flat however
long it trains; a loaded table's own CSV rows (and log) are copied in first,
so a saved CSV always covers every episode its table has seen. A session with
parallel actors adds the ``actor`` column (``ACTOR_CSV_HEADER``), as ``train``
does; a loaded table's CSV keeps the columns it began with.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from uarm_tui.atomic import PreparedFile, prepare_atomic
from uarm_tui.errors import UarmError
from uarm_tui.learn.episode_log import (
    ACTOR_CSV_HEADER, CSV_HEADER, LOG_FORMAT, copy_csv_rows, csv_header, csv_path, csv_row, log_episode, log_path,
)
from uarm_tui.learn.outputs import lock_name
from uarm_tui.learn.storage import SUFFIX, prepare_table

if TYPE_CHECKING:
    from uarm_tui.learn.episode import EpisodeResult
    from uarm_tui.learn.values import LearnedValues
    from uarm_tui.learn.run import TrainingRun

CHUNK = 1 << 16
MAX_COPIES = 10_000
DASHBOARD_HOLDER = "the uarm-tui dashboard (saving)"


class _Handler(logging.Handler):
    def __init__(self, handle: IO[str]) -> None:
        super().__init__()
        self.stream = handle

    def emit(self, record: logging.LogRecord) -> None:
        self.stream.write(self.format(record) + "\n")


class SessionHistory:
    """Every episode of a session's table so far, as CSV rows and log lines."""

    def __init__(self, previous_table: Path | None = None, upto: int = 0, actor_column: bool = False) -> None:
        self.csv: IO[str] = tempfile.TemporaryFile("w+", encoding="utf-8", newline="")
        self.log: IO[str] = tempfile.TemporaryFile("w+", encoding="utf-8", newline="")
        self.header = ACTOR_CSV_HEADER if actor_column else CSV_HEADER
        self.rows = 0
        self.missing_previous = False
        previous = csv_path(previous_table) if previous_table is not None and upto else None
        if previous is not None and previous.is_file():
            try:  # a loaded table's CSV keeps the columns it began with
                self.header = csv_header(previous)
            except UarmError:  # damaged: refused again (and dropped) below
                pass
        self.actor_column = self.header == ACTOR_CSV_HEADER
        self.csv.write(self.header)
        if previous is not None:
            try:
                self.rows = copy_csv_rows(previous, upto, self.csv.write) if previous.is_file() else 0
                self.missing_previous = not previous.is_file()
            except UarmError:  # damaged: the saved CSV starts after the table's episodes, as train's does
                self.csv.seek(0)
                self.csv.truncate()
                self.csv.write(self.header)
                self.rows, self.missing_previous = 0, True
            old_log = log_path(previous_table)
            if old_log.is_file():
                try:
                    self.log.write(old_log.read_text(encoding="utf-8"))
                except (OSError, UnicodeDecodeError):
                    self.log.write("(the previous log could not be read and was not copied)\n")
        self.logger = logging.Logger("uarm_tui.dashboard", logging.INFO)  # private: never the root logger
        handler = _Handler(self.log)
        handler.setFormatter(logging.Formatter(LOG_FORMAT))
        self.logger.addHandler(handler)

    def on_episode(self, run: "TrainingRun", result: "EpisodeResult") -> None:
        self.csv.write(csv_row(result, self.actor_column))
        self.rows += 1
        log_episode(self.logger, result, run.progress)

    def close(self) -> None:
        self.csv.close()
        self.log.close()

    # --- saving ----------------------------------------------------------------------
    def _prepare_csv(self, target: Path, upto: int) -> tuple[PreparedFile, dict[str, Any]]:
        """The rows of episodes ``<= upto`` as ``target`` (not yet visible), and their description."""
        digest = hashlib.sha256()
        info: dict[str, Any] = {"rows": 0, "first_episode": None, "last_episode": None}

        def write(h: IO[bytes]) -> None:
            self.csv.flush()
            self.csv.seek(0)
            for line in self.csv:
                if line != self.header:
                    episode = int(line.split(",", 1)[0])
                    if episode > upto:
                        break
                    info["first_episode"] = info["first_episode"] or episode
                    info["last_episode"] = episode
                    info["rows"] += 1
                data = line.encode("utf-8")
                digest.update(data)
                h.write(data)
            self.csv.seek(0, os.SEEK_END)

        prepared = prepare_atomic(target, write)
        info["sha256"] = digest.hexdigest()
        return prepared, info

    def _prepare_log(self, target: Path, note: str) -> PreparedFile:
        self.logger.info(note)

        def write(h: IO[bytes]) -> None:
            self.log.flush()
            self.log.seek(0)
            while True:
                text = self.log.read(CHUNK)
                if not text:
                    break
                h.write(text.encode("utf-8"))
            self.log.seek(0, os.SEEK_END)

        return prepare_atomic(target, write)

    def save_new(self, directory: Path, stem: str, values: "LearnedValues", manifest: dict[str, Any], upto: int) -> Path:
        """Save ``values`` with its CSV (rows up to ``upto``) and log under the first
        free ``STEM``, ``STEM-2``, ... in ``directory`` (no file of that stem may
        exist, and no other process may be writing it: the name is locked as
        ``train`` locks its own while it saves); returns the table's path. Nothing
        existing is ever replaced."""
        for copy in range(1, MAX_COPIES + 1):
            name = stem if copy == 1 else f"{stem}-{copy}"
            table_file = directory / f"{name}{SUFFIX}"
            files = (table_file, csv_path(table_file), log_path(table_file))
            if any(os.path.lexists(p) for p in files):
                continue
            lock = lock_name(directory, name, DASHBOARD_HOLDER)
            if lock is None:  # a train run (or another dashboard) is writing this name: the next one
                continue
            if not any(os.path.lexists(p) for p in files):  # (looked at again, now that nobody else may write them)
                break
            lock.release()
        else:
            raise UarmError(f"{MAX_COPIES} tables named {stem}-N already; clean up", directory)
        with lock:
            return self._save_as(table_file, values, manifest, upto)

    def _save_as(self, table_file: Path, values: "LearnedValues", manifest: dict[str, Any], upto: int) -> Path:
        csv_file, info = self._prepare_csv(csv_path(table_file), upto)
        parts = [csv_file]
        try:
            parts.append(self._prepare_log(log_path(table_file), f"saved {table_file} at episode {upto}"))
            parts.append(prepare_table(table_file, values, {**manifest, "episode_csv": info}))
        except BaseException:
            for p in parts:
                p.discard()
            raise
        for part in parts:  # CSV, log, then the table; each link fails rather than replace a file
            if part.commit_new([part.target]) is None:
                for rest in parts:
                    rest.discard()
                raise UarmError("was created by someone else while saving; save again", part.target)
        return table_file
