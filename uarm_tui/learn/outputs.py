"""Where a training run's files go, and committing them together.

A run writes ``NAME.npz`` (the table), ``NAME.episodes.csv`` and ``NAME.log``.
They are checked before any training (a directory, a device, a dangling link
is refused; an existing file needs ``--force``, or, when the name was not
chosen by the user, the next free name ``NAME-2``, ``NAME-3``, ... is taken),
streamed to temporary files while training, and committed at the end: every
file complete and fsynced first, then three renames (CSV, log, table), so a
crash can only leave a CSV ahead of its table, which a resume trims.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uarm_tui.atomic import check_writable_target, ensure_dir, is_temporary
from uarm_tui.errors import UarmError
from uarm_tui.learn.episode_log import RunFiles, csv_path, log_path
from uarm_tui.learn.optimum_log import OptimumLog, optimum_path
from uarm_tui.learn.storage import SUFFIX, prepare_table

if TYPE_CHECKING:
    from uarm_tui.learn.episode import EpisodeResult
    from uarm_tui.learn.observed_run import ObservedRun
    from uarm_tui.learn.interrupt import SigintLatch
    from uarm_tui.learn.values import LearnedValues

MAX_COPIES = 10_000


def run_name(agent: str, seed: int, scene: str | None = None) -> str:
    """A new run's default file stem: ``seed0``; ``sarsa-seed0`` for another learner;
    ``fine-seed0`` (the scene file's stem first) for a scene other than the default,
    so its tables and replays never sit among the default scene's under look-alike names."""
    who = "" if agent == "qlearning" else f"{agent}-"
    return f"{scene + '-' if scene else ''}{who}seed{seed}"


@dataclasses.dataclass(frozen=True)
class OutputPaths:
    """The three files of one run."""

    table: Path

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


def plan_outputs(out_dir: Path, name: str, *, chosen: bool, force: bool) -> OutputPaths:
    """The output files for ``name`` in ``out_dir``. An existing file is replaced
    only with ``force``; otherwise a name the user ``chosen`` is refused, and a
    default name moves on to the first free ``NAME-2``, ``NAME-3``, ..."""
    d = ensure_dir(out_dir)
    for copy in range(1, MAX_COPIES + 1):
        stem = name if copy == 1 else f"{name}-{copy}"
        paths = OutputPaths(d / f"{stem}{SUFFIX}")
        existing = _taken(paths)
        if existing is None or force:
            return paths
        if chosen:
            raise UarmError("already exists (pass --force to overwrite it, or choose another --name)", existing)
    raise UarmError(f"{MAX_COPIES} runs named {name}-N already; clean up or choose another --name", d)


def leftovers(paths: OutputPaths) -> list[str]:
    """Temporary files that a killed save of these outputs left behind (pointed out,
    never deleted: another run may still own them)."""
    prefixes = tuple(f".{p.name}" for p in paths.all())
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
