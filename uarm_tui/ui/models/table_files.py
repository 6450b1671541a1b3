"""The dashboard's table files: listing them, and saving under a name no other table has.

A dashboard save never replaces an existing file: the table, its episode CSV
and its log are written completely under temporary names (``.NAME.npz.tmp-XXXX``,
skipped by every listing), then hard-linked to the first free ``NAME``,
``NAME-2``, ... (see :class:`~uarm_tui.learn.session_history.SessionHistory`);
a link fails if the name was taken meanwhile, even by another process.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from typing import TYPE_CHECKING

from uarm_tui.atomic import ensure_dir, is_temporary
from uarm_tui.learn.storage import SUFFIX
from uarm_tui.paths import TABLE_DIR

if TYPE_CHECKING:
    from uarm_tui.learn.values import LearnedValues
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.session_history import SessionHistory
    from uarm_tui.learn.trainer import Progress


def table_stem(seed: int, agent: str, episodes: int) -> str:
    """``dashboard-seed0-ep02502``: who made it, from which seed, after how many episodes."""
    who = "dashboard" if agent == "qlearning" else f"dashboard-{agent}"
    return f"{who}-seed{seed}-ep{episodes:05d}"


def save_new_table(
    directory: Path,
    run: "TrainingRun",
    files: "SessionHistory",
    table: "LearnedValues | None" = None,
    progress: "Progress | None" = None,
) -> Path:
    """Save ``table`` (default the run's) as it was at ``progress`` (default now),
    with its episode CSV and run log, to the first free name in ``directory``,
    with the run's own manifest (settings, history, optimum); returns the path."""
    d = ensure_dir(directory)
    table = run.values if table is None else table
    progress = run.progress if progress is None else progress
    stem = table_stem(run.seed, run.agent, progress.episodes)
    return files.save_new(d, stem, table, run.manifest(progress=progress, saved_by="dashboard"), progress.episodes)


def table_files(directory: Path = TABLE_DIR) -> list[Path]:
    """``*.npz`` files of a directory, newest first, leaving out interrupted writes."""
    d = Path(directory)
    if not d.is_dir():
        return []
    try:
        files = [p for p in d.iterdir() if p.name.endswith(SUFFIX) and not is_temporary(p) and p.is_file()]
    except OSError:
        return []
    return sorted(files, key=lambda p: (-p.stat().st_mtime, p.name))


def describe_table(manifest: dict[str, Any]) -> str:
    """One line about a table for the picker."""
    p = manifest.get("progress", {})
    return (
        f"{p.get('episodes', '?')} episodes, seed {manifest.get('seed', '?')}, "
        f"{manifest.get('agent', '?')}, {manifest.get('created', '')}"
    )
