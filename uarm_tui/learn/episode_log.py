"""What a training run leaves besides its table: the episode CSV and the run log,
streamed while it runs and committed with the table (docs/architecture.md, "A run's files").
"""

from __future__ import annotations

import hashlib
import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator

from uarm_tui.atomic import StreamingFile, check_regular_file, describe_os_error
from uarm_tui.bounded_read import LineTooLong, capped_lines
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import MAX_ACTORS

if TYPE_CHECKING:
    from uarm_tui.learn.episode import Agent, EpisodeResult
    from uarm_tui.learn.run_state import Progress

CSV_COLUMNS = ("episode", "success", "reward", "actions", "explorations", "epsilon", "rule")
CSV_HEADER = ",".join(CSV_COLUMNS) + "\n"
# a run with parallel actors adds which actor played each episode (empty: the learner itself)
ACTOR_CSV_HEADER = CSV_HEADER[:-1] + ",actor\n"
CSV_HEADERS = (CSV_HEADER, ACTOR_CSV_HEADER)
CSV_SUFFIX = ".episodes.csv"
LOG_SUFFIX = ".log"
LOG_FORMAT = "%(asctime)s %(levelname)s %(message)s"
SUMMARY_EVERY = 500  # an INFO progress line every this many episodes


def _number(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def csv_row(r: "EpisodeResult", actor_column: bool = False) -> str:
    """One episode as a CSV line (deterministic text: same run, same bytes)."""
    row = f"{r.episode},{int(r.success)},{_number(r.reward)},{r.actions},{r.explorations},{r.epsilon:.12g},{r.rule}"
    if actor_column:
        return f"{row},{'' if r.actor is None else r.actor}\n"
    return row + "\n"


def csv_path(table_path: Path) -> Path:
    """The episode CSV that belongs to a table file: ``NAME.npz`` -> ``NAME.episodes.csv``."""
    return table_path.with_name(table_path.stem + CSV_SUFFIX)


def log_path(table_path: Path) -> Path:
    return table_path.with_name(table_path.stem + LOG_SUFFIX)


MAX_ROW_CHARS = 200  # an episode row is ~40 characters; a longer "row" is not one


def _row_problem(fields: list[str], actor_column: bool = False) -> str | None:
    """What is wrong with one split CSV row, or None (every column checked, so a
    resumed CSV never carries a damaged row into the new one)."""
    wanted = len(CSV_COLUMNS) + actor_column
    if len(fields) != wanted:
        return f"not an episode row ({len(fields)} columns, expected {wanted})"
    if actor_column:
        actor = fields.pop()
        if actor and not (actor.isascii() and actor.isdigit() and len(actor) <= 3 and int(actor) < MAX_ACTORS):
            return f"actor {actor[:20]!r} is not an actor's number (0 to {MAX_ACTORS - 1})"
    episode, success, reward, actions, explorations, epsilon, rule = fields
    if not (episode.isascii() and episode.isdigit() and int(episode) >= 1):
        return f"episode {episode[:20]!r} is not a whole number >= 1"
    if success not in ("0", "1"):
        return f"success {success[:20]!r} is not 0 or 1"
    for name, text in (("actions", actions), ("explorations", explorations), ("rule", rule)):
        if not (text.isascii() and text.isdigit()):
            return f"{name} {text[:20]!r} is not a whole number"
    if int(explorations) > int(actions):
        return f"explorations {explorations} exceed actions {actions}"
    for name, text, lo, hi in (("reward", reward, -math.inf, math.inf), ("epsilon", epsilon, 0.0, 1.0)):
        try:
            value = float(text)
        except ValueError:
            return f"{name} {text[:20]!r} is not a number"
        if not (math.isfinite(value) and lo <= value <= hi):
            return f"{name} {text[:20]!r} is out of range"
    return None


def csv_header(path: Path) -> str:
    """The header line of an episode CSV: one of :data:`CSV_HEADERS`, else refused."""
    check_regular_file(path, "episode CSV")
    try:
        with path.open("r", encoding="utf-8", newline="") as f:
            line = f.readline(len(ACTOR_CSV_HEADER) + 1)
    except UnicodeDecodeError:
        raise UarmError("not UTF-8 text", path) from None
    except OSError as exc:
        raise UarmError(f"cannot read: {describe_os_error(exc)}", path) from None
    if line not in CSV_HEADERS:
        raise UarmError(f"line 1: expected the header {CSV_HEADER.strip()!r} (or with ',actor')", path)
    return line


def copy_csv_rows(path: Path, upto: int, write: Callable[[str], None]) -> int:
    """Stream the previous run's rows for episodes ``<= upto`` into ``write``, validated.

    The rows must be consecutive and reach episode ``upto`` (the table's
    count); rows beyond it (a run that died between committing its CSV and its
    table) are dropped, so the CSV always matches the table it continues.
    Lines are read with a length limit, so a damaged file cannot make us
    allocate without bound. Returns the number of rows copied."""
    copied = 0
    last = None
    header = csv_header(path)
    actor_column = header == ACTOR_CSV_HEADER
    try:
        with path.open("r", encoding="utf-8", newline="") as f:
            f.readline(len(header) + 1)
            for number, line in _rows(f, path):
                if not line.endswith("\n"):
                    what = "longer than an episode row" if len(line) > MAX_ROW_CHARS else "incomplete (cut off?)"
                    raise UarmError(f"line {number}: {what}", path)
                problem = _row_problem(line[:-1].split(","), actor_column)
                if problem:
                    raise UarmError(f"line {number}: {problem}", path)
                episode = int(line.split(",", 1)[0])
                if last is not None and episode != last + 1:
                    raise UarmError(f"line {number}: episode {episode} does not follow {last}", path)
                if episode > upto:
                    break
                write(line)
                copied += 1
                last = episode
    except UnicodeDecodeError:
        raise UarmError("not UTF-8 text", path) from None
    except OSError as exc:
        raise UarmError(f"cannot read: {describe_os_error(exc)}", path) from None
    if upto and last != upto:
        raise UarmError(f"has rows up to episode {last or 0}, but its table has {upto} episodes", path)
    return copied


def _rows(handle: Any, path: Path) -> Iterator[tuple[int, str]]:
    """The CSV's rows after the header, numbered from line 2, each read with a length limit."""
    try:
        yield from capped_lines(handle, MAX_ROW_CHARS + 1, start=2)  # the row's characters, then its newline
    except LineTooLong as exc:
        raise UarmError(f"line {exc.number}: longer than an episode row", path) from None


class EpisodeCSV:
    """``<name>.episodes.csv``: one row per episode, streamed, committed with the table.

    ``previous`` (with ``upto``) is the CSV of the run being resumed; its rows are
    copied first. ``sha256`` is a running digest of everything written: saved in
    the table's manifest, it ties the CSV to its table, and ``previous_sha256`` (the
    resumed table's) must match the copied rows, so a CSV from another run (a
    crash between the commits of the CSV and of a ``--force``-d table) is caught."""

    def __init__(
        self, target: Path, previous: Path | None = None, upto: int = 0, previous_sha256: str | None = None,
        actor_column: bool = False,
    ) -> None:
        header = ACTOR_CSV_HEADER if actor_column else CSV_HEADER
        if previous is not None:  # a resumed CSV keeps the columns it began with
            try:
                header = csv_header(previous)
            except UarmError as exc:
                raise UarmError(f"{exc.problem} (move it away to resume without it)", exc.where) from None
        self.actor_column = header == ACTOR_CSV_HEADER
        self.file = StreamingFile(target)
        self._digest = hashlib.sha256()
        self.rows = 0
        self.first: int | None = None
        self.last: int | None = None
        self._put(header)
        if previous is not None:
            try:
                self.rows = copy_csv_rows(previous, upto, self._put_row)
                if previous_sha256 is not None and self.sha256 != previous_sha256:
                    raise UarmError(
                        f"rows 1 to {upto} are not the ones its table was trained with (another run's CSV?)", previous
                    )
            except UarmError as exc:
                self.file.abort()
                raise UarmError(f"{exc.problem} (move it away to resume without it)", exc.where) from None
            except BaseException:
                self.file.abort()
                raise

    def _put(self, text: str) -> None:
        self.file.write(text)
        self._digest.update(text.encode("utf-8"))

    def _put_row(self, line: str) -> None:
        self._put(line)
        episode = int(line.split(",", 1)[0])
        self.first = episode if self.first is None else self.first
        self.last = episode

    def write(self, result: "EpisodeResult") -> None:
        self._put(csv_row(result, self.actor_column))
        self.rows += 1
        self.first = result.episode if self.first is None else self.first
        self.last = result.episode

    @property
    def sha256(self) -> str:
        """Digest of the CSV as written so far (header included)."""
        return self._digest.hexdigest()

    def describe(self) -> dict[str, Any]:
        """For the table's manifest: which rows the committed CSV holds, and their digest."""
        return {"rows": self.rows, "first_episode": self.first, "last_episode": self.last, "sha256": self.sha256}


class _FileHandler(logging.Handler):
    """Writes log lines to a StreamingFile. Unlike logging.StreamHandler, a failed
    write (a full disk) is raised as the one-line error instead of printing a
    traceback and carrying on."""

    def __init__(self, file: StreamingFile) -> None:
        super().__init__()
        self.file = file

    def emit(self, record: logging.LogRecord) -> None:
        self.file.write(self.format(record) + "\n")


class RunLog:
    """``<name>.log``: a readable run log through :mod:`logging`, committed with the table."""

    def __init__(self, target: Path, level: int = logging.INFO, previous: Path | None = None) -> None:
        self.file = StreamingFile(target)
        if previous is not None and previous.is_file():
            try:
                self.file.copy_from(previous)
            except (OSError, UnicodeDecodeError):
                self.file.write("(the previous log could not be read and was not copied)\n")
        self.logger = logging.Logger("uarm_tui.train", level)  # private: never touches the root logger
        self._handler = _FileHandler(self.file)
        self._handler.setFormatter(logging.Formatter(LOG_FORMAT))
        self.logger.addHandler(self._handler)

    @property
    def debug(self) -> bool:
        return self.logger.isEnabledFor(logging.DEBUG)

    def close(self) -> None:
        self.logger.removeHandler(self._handler)


def trace_updates(agent: "Agent", logger: logging.Logger) -> None:
    """Log every Q update of ``agent`` at DEBUG, through the agent's update hook."""

    def hook(obs: int, action: int, old: float, new: float, reward: float, next_obs: int, terminated: bool) -> None:
        if old == new:  # planning backups that changed nothing: not worth a line
            return
        logger.debug(
            "update Q[%d, %d]: %.6g -> %.6g (reward %+g, next state %d%s)",
            obs, action, old, new, reward, next_obs, ", terminal" if terminated else "",
        )

    agent.update_hook = hook


def log_episode(log: logging.Logger, result: "EpisodeResult", progress: "Progress") -> None:
    """The run log's lines about one finished episode: its milestones, a summary
    every ``SUMMARY_EVERY`` episodes, and (at DEBUG) the episode itself."""
    k = result.episode
    if log.isEnabledFor(logging.DEBUG):
        log.debug(
            "episode %d: %s, reward %+g, %d actions (%d exploratory), epsilon %.6g, rule %d",
            k, result.outcome, result.reward, result.actions, result.explorations, result.epsilon, result.rule,
        )
    if progress.first_success == k:
        log.info("episode %d: first success (%d actions, reward %+g)", k, result.actions, result.reward)
    if progress.first_optimal == k:
        log.info("episode %d: first time the greedy policy is optimal (least actions, best return)", k)
    if k % SUMMARY_EVERY == 0:
        log.info("episode %d: %d successes so far, %d steps, epsilon %.6g", k, progress.successes, progress.steps, result.epsilon)


class RunFiles:
    """The CSV and the log of one run, opened together and committed or dropped together.

    ``finish()`` puts both completely on disk under their temporary names (the
    slow part); ``commit()`` then only renames them into place, CSV first, so a
    caller can commit them and the table in one short step."""

    def __init__(
        self,
        csv_target: Path,
        log_target: Path,
        level: int = logging.INFO,
        previous_table: Path | None = None,
        episodes_before: int = 0,
        previous_sha256: str | None = None,
        actor_column: bool = False,
    ) -> None:
        self.previous_csv_missing = False
        old_csv = previous_log = None
        if previous_table is not None and episodes_before:
            old_csv = csv_path(previous_table)
            if not old_csv.is_file():
                self.previous_csv_missing = True
                old_csv = None
            previous_log = log_path(previous_table)
        self.csv = EpisodeCSV(csv_target, old_csv, episodes_before, previous_sha256, actor_column)
        try:
            self.log = RunLog(log_target, level, previous_log)
        except BaseException:
            self.csv.file.abort()
            raise
        self.logger = self.log.logger

    def episode(self, result: "EpisodeResult", progress: "Progress") -> None:
        """Record one finished episode (``progress`` already counts it)."""
        self.csv.write(result)
        log_episode(self.logger, result, progress)

    def finish(self) -> None:
        """Flush and fsync both files (no more log lines after this)."""
        self.log.close()
        self.csv.file.finish()
        self.log.file.finish()

    def commit(self) -> tuple[Path, Path]:
        self.finish()
        return self.csv.file.commit(), self.log.file.commit()

    def abort(self) -> None:
        self.log.close()
        self.csv.file.abort()
        self.log.file.abort()
