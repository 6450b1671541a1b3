"""A scene as a person knows it: its file's name (``fine`` for ``scenes/fine.toml``),
``default`` for the built-in scene, and its digest only where no file has it.

The dashboard's header and its table list name scenes this way; a table's manifest
records the scene itself (and its digest), not the file it came from, so the
name is found by the digest among the files of ``scenes/``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uarm_tui.errors import UarmError

SCENE_DIR = Path("scenes")
MAX_SCENE_FILES = 200  # scene files read to find a name (a bound, not a limit anyone meets)
DEFAULT_NAME = "default"


def scene_label(scene: Any, config: Path | None = None, directory: Path = SCENE_DIR) -> str:
    """``default``, the stem of ``config`` (or of a file in ``directory``) whose scene
    it is, else the scene's digest."""
    return scene_labels([scene], config, directory)[0]


def scene_labels(scenes: list[Any], config: Path | None = None, directory: Path = SCENE_DIR) -> list[str]:
    """:func:`scene_label` of each scene, reading the scene files once."""
    from uarm_tui.sim.config import SceneConfig
    from uarm_tui.sim.factory import load_scene

    known = {SceneConfig().digest(): DEFAULT_NAME}
    wanted = {s.digest() for s in scenes} - set(known)
    files = [config] if config is not None else []
    if wanted and Path(directory).is_dir():
        files += sorted(Path(directory).glob("*.toml"))[:MAX_SCENE_FILES]
    for path in files:
        if not wanted:
            break
        try:
            digest = load_scene(path).digest()
        except (UarmError, OSError, ValueError):
            continue  # a broken file names nothing
        if digest in wanted:
            known[digest] = path.stem
            wanted.discard(digest)
    return [known.get(s.digest(), s.digest()) for s in scenes]
