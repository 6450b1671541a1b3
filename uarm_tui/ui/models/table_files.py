"""The dashboard's table files: listing them, and saving under a name no other table has
(docs/architecture.md, "A run's files").
"""

from __future__ import annotations

import dataclasses
import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uarm_tui.atomic import ensure_dir, is_temporary
from uarm_tui.errors import UarmError
from uarm_tui.learn.storage import SUFFIX
from uarm_tui.numbers import plural
from uarm_tui.paths import TABLE_DIR

if TYPE_CHECKING:
    from uarm_tui.learn.values import LearnedValues
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.session_history import SessionHistory
    from uarm_tui.learn.run_state import Progress


def table_stem(seed: int, agent: str, episodes: int) -> str:
    """``dashboard-seed0-ep02502``: who made it, from which seed, after how many episodes."""
    from uarm_tui.learn.agents import DEFAULT_LEARNER

    who = "dashboard" if agent == DEFAULT_LEARNER else f"dashboard-{agent}"  # the report's learner: no suffix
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
    stem = table_stem(run.seed, run.learner_name, progress.episodes)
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


def describe_table(manifest: dict[str, Any], created: bool = True) -> str:
    """``2,502 episodes, seed 0, qlearning, 2026-12-16T12:00:00+00:00``: a table in one line."""
    p = manifest.get("progress", {})
    episodes = p.get("episodes")
    when = f", {manifest.get('created', '')}" if created else ""
    done = plural(episodes, "episode") if isinstance(episodes, int) else "? episodes"
    return f"{done}, seed {manifest.get('seed', '?')}, {manifest.get('agent', '?')}{when}"


MAX_LISTED = 200  # tables whose manifests the load dialog reads (newest first)


@dataclasses.dataclass(frozen=True)
class TableEntry:
    """One table of the load dialog: whose scene it is, and a line about it."""

    path: Path
    scene_name: str  # its scene's file name (``fine``), ``default``, or the digest where no file has it
    same_scene: bool  # made for the scene the dashboard shows
    about: str
    scene: Any = None  # the scene it was made for (None: unreadable)


def list_tables(directory: Path, scene: Any, config: Path | None = None) -> list[TableEntry]:
    """The tables of ``directory`` (at most :data:`MAX_LISTED`), this scene's first,
    each with the name of its scene; an unreadable one says why."""
    from uarm_tui.learn.storage import load_manifest
    from uarm_tui.ui.models.scene_names import scene_labels

    read: list[tuple[Path, dict[str, Any] | None, Any, str]] = []
    for path in table_files(directory)[:MAX_LISTED]:
        try:
            manifest, made_for = load_manifest(path)
        except UarmError as exc:
            read.append((path, None, None, str(exc).removeprefix(f"{path}: ")))
            continue
        read.append((path, manifest, made_for, ""))
    names = iter(scene_labels([s for _, _, s, _ in read if s is not None], config))
    entries = []
    for path, manifest, made_for, problem in read:
        if manifest is None:
            entries.append(TableEntry(path, "?", False, f"unreadable: {problem}"))
            continue
        name = next(names)
        same = made_for.digest() == scene.digest()
        entries.append(TableEntry(path, name, same, f"scene {name} · {describe_table(manifest, created=False)} · {file_note(path)}", made_for))
    return sorted(entries, key=lambda e: not e.same_scene)  # stable: newest first within each


def file_note(path: Path) -> str:
    """``12 kB, 2026-12-16 12:00``: the file's size and time."""
    try:
        st = path.stat()
    except OSError:
        return ""
    when = datetime.datetime.fromtimestamp(st.st_mtime).strftime("%Y-%m-%d %H:%M")
    return f"{st.st_size / 1024:,.0f} kB, {when}"
