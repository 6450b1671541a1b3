"""Scenes by name: what names a run's outputs (``fine-seed0``), and a table refused
for another scene in words (``made for the default scene, not for scenes/fine.toml``)
with the tables of the scene asked for, never two bare digests.

Kept free of heavy imports at module level, like the rest of ``commands``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uarm_tui.errors import UarmError
from uarm_tui.paths import DEFAULT_TABLE

MAX_TABLES_SCANNED = 200  # tables read to name those of a scene (an error message's hint)
MAX_SCENE_FILES = 50  # files of scenes/ read to name a scene


def scene_name(scene: Any, config: Path | None) -> str | None:
    """What names a scene's outputs: the config file's stem (``fine`` for
    ``scenes/fine.toml``) when its scene is not the default one; ``None`` for the
    default scene, whose outputs keep their plain names (``seed0``)."""
    from uarm_tui.sim.config import SceneConfig

    if scene.digest() == SceneConfig().digest():
        return None
    return config.stem if config is not None else None


def describe_scene(scene: Any, config: Path | None = None) -> str:
    """A scene as a person knows it: ``the default scene``, ``scenes/fine.toml`` (the
    config file given, or a file of ``scenes/`` with that scene), else ``scene <digest>``."""
    from uarm_tui.sim.config import SceneConfig

    digest = scene.digest()
    if digest == SceneConfig().digest():
        return "the default scene"
    candidates = ([config] if config is not None else []) + sorted(Path("scenes").glob("*.toml"))[:MAX_SCENE_FILES]
    from uarm_tui.sim.factory import load_scene

    for path in candidates:
        try:
            if load_scene(path).digest() == digest:
                return str(path)
        except (UarmError, OSError):
            continue
    return f"scene {digest}"


def tables_of_scene(scene: Any, directory: Path = DEFAULT_TABLE.parent) -> list[Path]:
    """The tables in ``directory`` made for ``scene`` (at most ``MAX_TABLES_SCANNED`` read; unreadable ones skipped).
    Only their manifests are read: a network's weights would cost loading torch (seconds) for one hint."""
    from uarm_tui.learn.storage import SUFFIX, load_manifest

    if not directory.is_dir():
        return []
    found = []
    for path in sorted(directory.glob(f"*{SUFFIX}"))[:MAX_TABLES_SCANNED]:
        try:
            if load_manifest(path)[1].digest() == scene.digest():
                found.append(path)
        except (UarmError, OSError):
            continue
    return found


def require_table_scene(loaded: Any, scene: Any, config: Path | None, fix: str) -> None:
    """A table must be of the scene asked for. If not, say whose scene it is, by name,
    and which tables of the asked scene exist: ``saved_tables/default.npz: made for the
    default scene, not for scenes/fine.toml; tables of scenes/fine.toml: saved_tables/fine-seed0.npz (pass --table PATH)``."""
    if loaded.scene.digest() == scene.digest():
        return
    asked = describe_scene(scene, config)
    mine = [p for p in tables_of_scene(scene) if p.resolve() != loaded.path.resolve()]
    if mine:
        hint = f"tables of {asked}: {', '.join(map(str, mine[:5]))}{' ...' if len(mine) > 5 else ''} (pass --table PATH)"
    else:
        if asked == "the default scene":
            train = " (train one: uarm-tui train)"
        elif scene_name(scene, config) is not None:
            train = f" (train one: uarm-tui train --config {config})"
        else:  # a scene of flags (--max-actions), no file to name
            train = f"; {fix}"
        hint = f"no table of {asked} in {DEFAULT_TABLE.parent}/ yet{train}"
    raise UarmError(f"made for {describe_scene(loaded.scene)}, not for {asked}; {hint}", loaded.path)
