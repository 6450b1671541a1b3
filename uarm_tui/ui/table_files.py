"""The dashboard's table files: listing them, and saving under a name no other table has.

A dashboard save never replaces an existing file: the table is written
completely under a temporary name (``.NAME.tmp-XXXX.npz``, skipped by every
listing), then hard-linked to the first free ``NAME.npz``, ``NAME-2.npz``, ...;
the link fails if the name was taken meanwhile, even by another process.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path
from typing import Any

from uarm_tui.atomic import TMP_MARK, _fsync_dir, describe_os_error, ensure_dir, is_temporary
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.storage import SUFFIX, make_manifest, save_table
from uarm_tui.learn.trainer import Progress
from uarm_tui.sim.config import SceneConfig

TABLE_DIR = Path("saved_tables")
MAX_COPIES = 10_000


def table_stem(seed: int, agent: str, episodes: int) -> str:
    """``dashboard-seed0-ep02502``: who made it, from which seed, after how many episodes."""
    who = "dashboard" if agent == "qlearning" else f"dashboard-{agent}"
    return f"{who}-seed{seed}-ep{episodes:05d}"


def save_new_table(
    directory: Path,
    stem: str,
    table: QTable,
    *,
    scene: SceneConfig,
    learn: LearnConfig,
    seed: int,
    agent: str,
    progress: Progress,
    stop_reason: str | None,
) -> Path:
    """Save atomically to the first free name in ``directory``; returns the path."""
    d = ensure_dir(directory)
    manifest = make_manifest(scene, learn, seed, agent, vars(progress), stop_reason, saved_by="dashboard")
    staged = d / f".{stem}{TMP_MARK}{secrets.token_hex(4)}{SUFFIX}"
    save_table(staged, table, manifest)
    try:
        for copy in range(1, MAX_COPIES + 1):
            target = d / (f"{stem}{SUFFIX}" if copy == 1 else f"{stem}-{copy}{SUFFIX}")
            if os.path.lexists(target):
                continue
            try:
                os.link(staged, target)
            except FileExistsError:
                continue
            except OSError:  # no hard links here: the small window between check and replace remains
                if os.path.lexists(target):
                    continue
                os.replace(staged, target)
            _fsync_dir(d)
            return target
        raise UarmError(f"{MAX_COPIES} tables named {stem}-N already; clean up", d)
    except OSError as exc:
        raise UarmError(f"cannot write: {describe_os_error(exc)}", d) from None
    finally:
        try:
            os.unlink(staged)
        except OSError:
            pass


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
