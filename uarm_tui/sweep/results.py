"""``results.csv``: one row per finished run, appended as runs finish.

Only the sweep's own process writes it. The header is written atomically when
the file is created; each row is then one ``write`` of a complete line on an
``O_APPEND`` descriptor, followed by ``fsync``, so a crash or Ctrl-C loses no
finished row. If a write fails half-way (full disk) the file is cut back to
its last complete line. A line without its newline (a machine that lost power
mid-write) is a *torn* line: reading refuses the file, naming the line, unless
asked to repair it (the torn row is dropped by an atomic rewrite and its run
is simply redone). An exclusive lock, taken before the file is read, keeps two
sweeps from using one file at once.

Columns (docs/sweeps.md): the key, ``status`` (``ok`` or ``error``), the
run's settings (scene name and digest, agent, seed, budget, every learning
setting), its figures (the run summary's fields), ``error`` and ``wall_time``.
The parallel-actor settings (``ACTOR_SETTINGS``) are columns only in a file
created for runs that set one of them: the results of a sweep without actors
keep the columns they had before actors existed.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import os
import re
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from uarm_tui.atomic import check_regular_file, check_writable_target, describe_os_error, prepare_atomic, write_atomic
from uarm_tui.errors import UarmError
from uarm_tui.locks import LOCK_ATTEMPTS, same_file, try_lock
from uarm_tui.sweep.plan import KEY_LENGTH, Run

SETTINGS_COLUMNS = ("scene", "scene_digest", "agent", "seed", "budget")
NOT_SUMMARY = ("seed", "agent", "wall_time", "test", "curves", "actor_report")  # settings, the last column, not in rows


@functools.lru_cache(maxsize=None)
def summary_columns() -> tuple[str, ...]:
    """The run summary's fields (``learn.run.RunSummary.row()``), in its order, minus seed and
    agent (settings columns) and wall_time (the last column): a new field gets a column."""
    from uarm_tui.learn.run import RunSummary

    return tuple(f.name for f in dataclasses.fields(RunSummary) if f.name not in NOT_SUMMARY)


OK, ERROR = "ok", "error"
KEY_PATTERN = re.compile(rf"[0-9a-f]{{{KEY_LENGTH}}}")
MAX_ERROR_TEXT = 300
SYNC_INTERVAL = 0.2  # seconds between fsyncs of appended rows (group commit)


ACTOR_SETTINGS = ("actors", "publish_every", "actor_mode", "actor_epsilon")  # columns only where runs set them


def learn_columns(actors: bool = True) -> tuple[str, ...]:
    """Every learning setting (``actors`` False: but the parallel-actor ones)."""
    from uarm_tui.learn.config import LearnConfig

    names = tuple(f.name for f in dataclasses.fields(LearnConfig))
    clash = set(names) & set(SETTINGS_COLUMNS + summary_columns() + ("key", "status", "error", "wall_time"))
    assert not clash, f"learning settings named like results columns: {clash}"
    return names if actors else tuple(n for n in names if n not in ACTOR_SETTINGS)


def columns(actors: bool = False) -> tuple[str, ...]:
    """A results file's columns; ``actors``: with the parallel-actor settings."""
    return ("key", "status", *SETTINGS_COLUMNS, *learn_columns(actors), *summary_columns(), "error", "wall_time")


def uses_actors(runs: Iterable[Run]) -> bool:
    """Does any run set a parallel-actor setting (its file then has their columns)?"""
    return any(name in r.learn for r in runs for name in ACTOR_SETTINGS)


def format_value(value: Any) -> str:
    """CSV text that reads back exactly: ``repr`` for floats, ``true``/``false``, empty for None."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return " ".join(str(value).splitlines())  # a row is one line, whatever a scene is named


def parse_value(text: str) -> Any:
    """The inverse of :func:`format_value` for the report (numbers, booleans, text)."""
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text, 10)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def row_for(run: Run, summary: Mapping[str, Any] | None, error: str | None, wall_time: float) -> dict[str, Any]:
    """The results row of a run: its settings, and its summary or its error."""
    row: dict[str, Any] = {
        "key": run.key, "status": OK if error is None else ERROR, "scene": run.scene_name,
        "scene_digest": run.scene_digest, "agent": run.agent, "seed": run.seed, "budget": run.budget,
    }
    row.update({name: run.learn.get(name) for name in learn_columns(uses_actors((run,)))})
    for name in summary_columns():
        row[name] = None if summary is None else summary.get(name)
    row["error"] = None if error is None else " ".join(error.split())[:MAX_ERROR_TEXT]
    row["wall_time"] = wall_time
    return row


def encode_row(row: Mapping[str, Any], names: Sequence[str]) -> bytes:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow([format_value(row.get(n)) for n in names])
    return buffer.getvalue().encode("utf-8")


@dataclasses.dataclass
class Contents:
    """What a results file holds: its rows (as text, by column) and where a torn tail starts."""

    header: tuple[str, ...]
    rows: list[dict[str, str]]
    torn_line: int | None = None  # 1-based line number of an incomplete last line
    complete_bytes: int = 0  # length of the file up to its last complete line


def read_results(path: Path, expect: Sequence[str] | None = None, also: Sequence[Sequence[str]] = ()) -> Contents:
    """Read and validate a results file. A torn last line is reported in ``torn_line``
    (never returned as a row); any other damage is a one-line error naming the line.
    ``expect``: the header it must have (or one of ``also``)."""
    check_regular_file(path, "results file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise UarmError(f"cannot read: {describe_os_error(exc)}", path) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise UarmError("not UTF-8 text: not a sweep results file", path) from None
    if "\r" in text:
        line = text.count("\n", 0, text.index("\r")) + 1
        raise UarmError(f"line {line} ends with CR LF (the file was edited or converted): a sweep writes LF "
                        "line endings only, and an edited results file is refused", path)
    lines = text.split("\n")
    tail = lines.pop()  # "" when the file ends with a newline; else an incomplete line
    if not lines:
        raise UarmError("no complete header line: not a sweep results file (or a torn write)", path)
    header = tuple(_fields(lines[0], path, 1))
    if "key" not in header or "status" not in header:
        raise UarmError("not a sweep results file (its header has no key and status columns)", path)
    if expect is not None and header != tuple(expect) and header not in {tuple(a) for a in also}:
        missing = [c for c in expect if c not in header]
        extra = [c for c in header if c not in expect]
        detail = "; ".join(x for x in (
            f"missing {', '.join(missing)}" if missing else "", f"unknown {', '.join(extra)}" if extra else "",
        ) if x) or "another column order"
        raise UarmError(
            f"its columns differ from this version's ({detail}); write to a new results file", path,
        )
    rows: list[dict[str, str]] = []
    seen: dict[str, int] = {}
    for number, line in enumerate(lines[1:], start=2):
        fields = _fields(line, path, number)
        if len(fields) != len(header):
            raise UarmError(f"line {number} has {len(fields)} fields, the header {len(header)}: damaged", path)
        row = dict(zip(header, fields))
        if not KEY_PATTERN.fullmatch(row["key"]) or row["status"] not in (OK, ERROR):
            raise UarmError(f"line {number} is not a results row (bad key or status)", path)
        if row["key"] in seen:
            raise UarmError(f"line {number} repeats the run of line {seen[row['key']]} (key {row['key']})", path)
        seen[row["key"]] = number
        rows.append(row)
    torn = len(lines) + 1 if tail else None
    return Contents(header, rows, torn, len(raw) - len(tail.encode("utf-8")))


NO_ACTOR_COLUMNS = ("has no columns for the parallel-actor settings, which this sweep's runs set ([learn] actors, "
                    "publish_every, actor_mode, actor_epsilon): write to a new results file (--out)")


def read_checked(path: Path, actors: bool = False) -> Contents:
    """A results file whose header is this version's, with the parallel-actor columns
    or without them (``actors``: the runs set them, so only with them): what a sweep,
    its dry run and the report all accept, so that none of them reads figures from a
    column that moved or is missing."""
    names = columns(actors)
    contents = read_results(path, names, also=(columns(not actors),))
    if contents.header not in (names, columns(True)):
        raise UarmError(NO_ACTOR_COLUMNS, path)
    return contents


def _fields(line: str, path: Path, number: int) -> list[str]:
    try:
        parsed = list(csv.reader([line], strict=True))
    except csv.Error as exc:
        raise UarmError(f"line {number} is not valid CSV ({exc})", path) from None
    if len(parsed) != 1:
        raise UarmError(f"line {number} is not one CSV row", path)
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="").writerow(parsed[0])
    if buffer.getvalue() != line:  # e.g. a stray quote, which the reader would silently swallow
        raise UarmError(f"line {number} is not written as a sweep writes it (a stray quote?): edited or damaged", path)
    return parsed[0]


def torn_message(line: int) -> str:
    return (
        f"line {line} is incomplete (a write was cut off, e.g. by a power loss); "
        "pass --repair to drop it (its run is redone) or fix the file by hand"
    )


BUSY = "another sweep is writing this results file (wait for it to finish, or use another --out)"


class ResultsFile:
    """The results file of one sweep, locked from the moment it is opened until it is
    closed (``with`` or :meth:`close`): the lock is taken *before* the file is read, so
    a read-modify-write (``--repair``, ``--retry-failed``) can never replace the file
    under another sweep that is appending to it; a second sweep is refused at once.

    ``drop(row)`` removes rows before the sweep runs (their runs are redone), by an
    atomic rewrite under the lock; ``drop_failed`` drops the failed runs' rows.
    ``actors``: the runs set parallel-actor settings, so a new file gets their
    columns, and a file without them is refused; a file with them takes any run."""

    def __init__(self, path: Path, *, repair: bool = False, drop_failed: bool = False,
                 drop: Callable[[Mapping[str, str]], bool] | None = None, actors: bool = False) -> None:
        self.path = Path(path)
        self.names = columns(actors)
        self.repaired: int | None = None
        self.dropped = 0
        self._synced = 0.0
        self._fd = -1
        check_writable_target(self.path)
        self._fd = self._open_locked()
        try:
            self.rows = self._read(repair, drop, drop_failed)
        except BaseException:
            self.close()
            raise
        self.keys = {r["key"] for r in self.rows}

    def _header(self, handle: Any) -> None:
        handle.write(encode_row(dict(zip(self.names, self.names)), self.names))

    def _open_locked(self) -> int:
        """The file open for appending and locked; created (header only) if it does not exist,
        never replacing one that another process created meanwhile."""
        for _ in range(LOCK_ATTEMPTS):
            if not os.path.lexists(self.path):
                prepare_atomic(self.path, self._header).commit_new([self.path])
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
            except FileNotFoundError:
                continue
            except OSError as exc:
                raise UarmError(f"cannot write: {describe_os_error(exc)}", self.path) from None
            if not try_lock(fd):
                os.close(fd)
                raise UarmError(BUSY, self.path)
            if same_file(fd, self.path):
                return fd
            os.close(fd)  # we locked a file that had just been replaced: lock the new one
        raise UarmError(BUSY, self.path)

    def _read(self, repair: bool, drop: Callable[[Mapping[str, str]], bool] | None, drop_failed: bool) -> list[dict[str, str]]:
        contents = read_checked(self.path, actors=self.names == columns(True))
        if contents.header == columns(True):
            self.names = contents.header  # a file with the actor columns: its rows keep them, runs without actors too
        if contents.torn_line is not None and not repair:
            raise UarmError(torn_message(contents.torn_line), self.path)
        kept = [r for r in contents.rows
                if not (drop_failed and r["status"] == ERROR) and not (drop is not None and drop(r))]
        if contents.torn_line is not None or len(kept) != len(contents.rows):
            self.repaired = contents.torn_line
            self.dropped = len(contents.rows) - len(kept)
            self._rewrite(kept)
        return kept

    def _rewrite(self, rows: Iterable[Mapping[str, str]]) -> None:
        """Replace the file atomically, still holding the lock: the old file's lock is
        released only once the new file is locked."""
        def write(handle: Any) -> None:
            self._header(handle)
            for row in rows:
                buffer = io.StringIO()
                csv.writer(buffer, lineterminator="\n").writerow([row[n] for n in self.names])
                handle.write(buffer.getvalue().encode("utf-8"))

        write_atomic(self.path, write)
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        except OSError as exc:
            raise UarmError(f"cannot write: {describe_os_error(exc)}", self.path) from None
        if not try_lock(fd):
            os.close(fd)
            raise UarmError(BUSY, self.path)
        os.close(self._fd)
        self._fd = fd

    def __enter__(self) -> "ResultsFile":
        if self._fd < 0:
            raise UarmError("the results file was already closed", self.path)
        return self

    def append(self, row: Mapping[str, Any]) -> None:
        """One complete line or nothing (a failed write is cut back). Once ``write``
        returns, the row survives the process (a crash, SIGKILL); it is fsynced at
        most ``SYNC_INTERVAL`` later (and on close), so a power loss can cost only
        the last fraction of a second of rows, which are then simply run again."""
        data = encode_row(row, self.names)
        size = os.fstat(self._fd).st_size
        try:
            view = memoryview(data)
            while view:
                written = os.write(self._fd, view)
                view = view[written:]
            now = time.monotonic()
            if now - self._synced >= SYNC_INTERVAL:
                os.fsync(self._fd)
                self._synced = now
        except OSError as exc:
            try:
                os.ftruncate(self._fd, size)
            except OSError:
                pass
            raise UarmError(f"cannot write: {describe_os_error(exc)}", self.path) from None
        self.keys.add(str(row["key"]))

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Sync and close the file, which releases the lock."""
        if self._fd >= 0:
            try:
                os.fsync(self._fd)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = -1

    def __del__(self) -> None:  # a file opened and never entered (an error in between)
        if getattr(self, "_fd", -1) >= 0:
            os.close(self._fd)
            self._fd = -1


TEXT_COLUMNS = ("key", "status", "scene", "scene_digest", "agent", "stop_reason", "table_checksum", "error")


def text_columns() -> set[str]:
    """Columns that stay text when read back (a key or a checksum may be all digits)."""
    import typing

    from uarm_tui.learn.config import LearnConfig

    hints = typing.get_type_hints(LearnConfig)
    return set(TEXT_COLUMNS) | {name for name in learn_columns() if hints.get(name) in (str, typing.Optional[str])}


def column_kinds() -> dict[str, type]:
    """The type of each typed column (``int``, ``float`` or ``bool``); the others are text."""
    import typing

    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import RunSummary

    kinds: dict[str, type] = {"seed": int, "budget": int, "wall_time": float}
    for cls, names in ((LearnConfig, learn_columns()), (RunSummary, summary_columns())):
        hints = typing.get_type_hints(cls)
        for name in names:
            kind = next((t for t in (bool, int, float) if hints.get(name) in (t, typing.Optional[t])), None)
            if kind is not None:
                kinds[name] = kind
    return kinds


def _check_kind(value: Any, kind: type, name: str, text: str, line: int, path: Path) -> None:
    if value is None:
        return
    fits = isinstance(value, bool) if kind is bool else (
        not isinstance(value, bool) and isinstance(value, (int, float) if kind is float else int))
    if not fits:
        what = {bool: "true or false", int: "an integer", float: "a number"}[kind]
        raise UarmError(f"line {line}: column {name} must be {what}, got {show_text(text)}: edited or damaged", path)


def show_text(text: str, most: int = 40) -> str:
    return repr(text if len(text) <= most else text[:most] + "...")


def load_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a results file with typed values, for the report; a torn file is refused,
    and so are columns other than this version's (as a sweep refuses them) and a value of
    the wrong type in a typed column (a number written by hand)."""
    contents = read_checked(path)
    if contents.torn_line is not None:
        raise UarmError(torn_message(contents.torn_line).replace("pass --repair", "run the sweep with --repair"), path)
    text = text_columns()
    kinds = column_kinds()
    rows = []
    for line, row in enumerate(contents.rows, start=2):
        typed = {k: (v if k in text and v != "" else parse_value(v)) for k, v in row.items()}
        for name, kind in kinds.items():
            if name in typed:
                _check_kind(typed[name], kind, name, row[name], line, path)
        rows.append(typed)
    return rows
