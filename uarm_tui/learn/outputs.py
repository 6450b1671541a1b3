"""Where a training run's files go, and committing them together, under a locked name
(docs/architecture.md, "A run's files").
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import shlex
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uarm_tui.atomic import TMP_MARK, check_writable_target, ensure_dir, is_temporary
from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import DEFAULT_LEARNER
from uarm_tui.learn.episode_log import RunFiles, csv_path, log_path
from uarm_tui.learn.optimum_log import OptimumLog, optimum_path
from uarm_tui.learn.storage import SUFFIX, load_manifest, prepare_table
from uarm_tui.learn.stopping import INTERRUPTED  # a manifest's stop_reason after Ctrl-C
from uarm_tui.locks import FileLock, holder_text, lock_path, read_holder

if TYPE_CHECKING:
    from uarm_tui.learn.episode import EpisodeResult
    from uarm_tui.learn.observed_run import ObservedRun
    from uarm_tui.learn.interrupt import SigintLatch
    from uarm_tui.learn.values import LearnedValues

MAX_COPIES = 10_000
TRAIN_HOLDER = "uarm-tui train"


def run_name(agent: str, seed: int, scene: str | None = None) -> str:
    """A new run's default file stem: ``seed0``; ``sarsa-seed0`` for another learner;
    ``fine-seed0`` (the scene file's stem first) for a scene other than the default,
    so its tables and replays never sit among the default scene's under look-alike names."""
    who = "" if agent == DEFAULT_LEARNER else f"{agent}-"
    return f"{scene + '-' if scene else ''}{who}seed{seed}"


@dataclasses.dataclass(frozen=True)
class OutputPaths:
    """The files of one run and, once :func:`plan_outputs` chose them, the lock on
    their name (held until :meth:`release`); ``passed_over`` says why the name
    asked for was not taken (``None``: it was)."""

    table: Path
    lock: FileLock | None = dataclasses.field(default=None, compare=False, repr=False)
    passed_over: str | None = dataclasses.field(default=None, compare=False)

    @property
    def csv(self) -> Path:
        return csv_path(self.table)

    @property
    def log(self) -> Path:
        return log_path(self.table)

    @property
    def optimum(self) -> Path:
        return optimum_path(self.table)

    def all(self) -> tuple[Path, ...]:
        return (self.table, self.csv, self.log, self.optimum)

    def release(self) -> None:
        """Let the name go (the run is over); another run may now write it."""
        if self.lock is not None:
            self.lock.release()


def lock_name(directory: Path, stem: str, holder: str) -> FileLock | None:
    """The lock on the name ``stem`` in ``directory`` (``.STEM.lock``): whoever writes
    ``STEM.npz``, its CSV or its log holds it for as long as it does (``train`` for
    its whole run, a dashboard save while it saves). ``None``: a live process holds it."""
    return FileLock.try_acquire(lock_path(directory, stem), holder_text(holder))


def holder_of(directory: Path, stem: str) -> str:
    """Who holds the name: ``pid 1234, uarm-tui train, since ...; lock DIR/.STEM.lock``."""
    where = lock_path(directory, stem)
    return f"{read_holder(where)}; lock {where}"


def interrupted_after(table: Path) -> int | None:
    """The episode count of a table saved by a run that was interrupted (Ctrl-C), else ``None``."""
    try:
        manifest, _ = load_manifest(table)
    except UarmError:
        return None
    episodes = manifest["progress"]["episodes"]
    return episodes if manifest.get("stop_reason") == INTERRUPTED else None


def resume_command(table: Path) -> str:
    return f"uarm-tui train --table {shlex.quote(str(table))} --force"


def _taken(paths: OutputPaths) -> Path | None:
    """The first of the three that exists (as anything), refusing odd targets."""
    found = None
    for path in paths.all():
        if path.is_dir():
            raise UarmError("is a directory; choose another --name", path)
        check_writable_target(path)  # a device, a dangling link: refused before any training
        if found is None and os.path.lexists(path):
            found = path
    return found


def _existing(paths: OutputPaths) -> str:
    """Why existing files stop a new run under this name, and what to do: an interrupted
    run is resumed (``--force`` alone would throw it away), anything else overwritten."""
    episodes = interrupted_after(paths.table)
    if episodes is None:
        return "already exists (pass --force to overwrite it, or choose another --name)"
    return (
        f"holds a run interrupted after episode {episodes:,}: resume it with {resume_command(paths.table)} "
        "(--force without --table discards it and starts over; or choose another --name)"
    )


def _kept(paths: OutputPaths) -> str:
    """Why a default name was passed over because its files exist (said once, for the first)."""
    episodes = interrupted_after(paths.table)
    if episodes is None:
        return f"{paths.table} exists (kept)"
    return (f"{paths.table} holds a run interrupted after episode {episodes:,} "
            f"(kept; resume it with {resume_command(paths.table)})")


def plan_outputs(out_dir: Path, name: str, *, chosen: bool, force: bool, holder: str = TRAIN_HOLDER) -> OutputPaths:
    """The output files for ``name`` in ``out_dir``, their name locked (see :func:`lock_name`;
    ``release()`` them when the run is over). A name another live run is writing is
    refused when ``chosen`` or ``force``, otherwise passed over; an existing file is
    replaced only with ``force``; otherwise a name the user ``chosen`` is refused, and
    a default name moves on to the first free ``NAME-2``, ``NAME-3``, ..."""
    d = ensure_dir(out_dir)
    passed_over = None
    for copy in range(1, MAX_COPIES + 1):
        stem = name if copy == 1 else f"{name}-{copy}"
        paths = OutputPaths(d / f"{stem}{SUFFIX}")
        lock = lock_name(d, stem, holder)
        if lock is None:
            if chosen or force:
                raise UarmError(
                    f"another run is writing it ({holder_of(d, stem)}); wait for it to finish, or choose another --name",
                    paths.table,
                )
            passed_over = passed_over or f"{paths.table} is being written by another run ({holder_of(d, stem)})"
            continue
        try:
            existing = _taken(paths)
        except BaseException:
            lock.release()
            raise
        if existing is None or force:
            return dataclasses.replace(paths, lock=lock, passed_over=passed_over)
        lock.release()
        if chosen:
            raise UarmError(_existing(paths), existing)
        passed_over = passed_over or _kept(paths)
    raise UarmError(f"{MAX_COPIES} runs named {name}-N already; clean up or choose another --name", d)


def leftovers(paths: OutputPaths) -> list[str]:
    """Temporary files that a killed save of these outputs left behind (pointed out,
    never deleted). Only meaningful while holding the name's lock: every writer of
    these files holds it, so no live run owns them then."""
    prefixes = tuple(f".{p.name}{TMP_MARK}" for p in paths.all())
    try:
        return sorted(p.name for p in paths.table.parent.iterdir() if is_temporary(p) and p.name.startswith(prefixes))
    except OSError:
        return []


class RunOutputs:
    """The files of one headless run: the CSV and log streamed while it trains,
    then all three committed in order. Use as an observer of a TrainingRun."""

    def __init__(
        self,
        paths: OutputPaths,
        level: int = logging.INFO,
        resumed: Path | None = None,
        episodes_before: int = 0,
        previous_sha256: str | None = None,
        qstar_every: int | None = None,
        actor_column: bool = False,
    ) -> None:
        self.paths = paths
        self.leftovers = leftovers(paths)  # before this run makes its own temporary files
        self.files = RunFiles(paths.csv, paths.log, level, resumed, episodes_before, previous_sha256, actor_column)
        self.logger = self.files.logger
        self.optimum: OptimumLog | None = None
        if qstar_every is not None:
            try:
                self.optimum = OptimumLog(optimum_path(paths.table), qstar_every)
            except BaseException:
                self.files.abort()
                raise

    def on_episode(self, run: "ObservedRun", result: "EpisodeResult") -> None:
        self.files.episode(result, run.progress)
        if self.optimum is not None:
            self.optimum.on_episode(run, result)

    def commit(self, values: "LearnedValues", manifest: dict[str, Any], latch: "SigintLatch | None") -> None:
        """The slow part first, interruptible: every file complete on disk under its
        temporary name. Then only renames, with a second Ctrl-C held back until
        they are done: CSV, log, table."""
        prepared = None
        try:
            prepared = prepare_table(self.paths.table, values, manifest)
            self.files.finish()
            if self.optimum is not None:
                self.optimum.file.finish()
            with latch.deferred() if latch is not None else contextlib.nullcontext():
                self.files.commit()
                if self.optimum is not None:
                    self.optimum.file.commit()
                prepared.commit()
        except BaseException:
            self.abort()
            if prepared is not None:
                prepared.discard()
            raise

    def abort(self) -> None:
        self.files.abort()
        if self.optimum is not None:
            self.optimum.file.abort()
