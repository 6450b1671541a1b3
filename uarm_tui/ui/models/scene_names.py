"""A scene as a person knows it: its file's name (``fine`` for ``scenes/fine.toml``),
``default`` for the built-in scene, and its digest only where no file has it. A
scene that is one of those but for its view (``uarm-tui --agent dqn`` reads the
default scene's features) is that name with the view: ``default (features)``.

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
    named: list[tuple[Any, str]] = [(SceneConfig(), DEFAULT_NAME)]  # the scenes with a name, to match views against
    wanted = {s.digest() for s in scenes} - set(known)
    files = [config] if config is not None else []
    if wanted and Path(directory).is_dir():
        files += sorted(Path(directory).glob("*.toml"))[:MAX_SCENE_FILES]
    for path in files:
        if not wanted:
            break
        try:
            scene = load_scene(path)
        except (UarmError, OSError, ValueError):
            continue  # a broken file names nothing
        named.append((scene, path.stem))
        if scene.digest() in wanted:
            known[scene.digest()] = path.stem
            wanted.discard(scene.digest())
    for s in scenes:
        if s.digest() in wanted:
            name = next((n for base, n in named if _in_view(base, s.observation) == s.digest()), None)
            if name is not None:
                known[s.digest()] = f"{name} ({s.observation})"
    return [known.get(s.digest(), s.digest()) for s in scenes]


def _in_view(scene: Any, observation: str) -> str | None:
    """The digest of ``scene`` read with another ``observation`` (``None``: that view is invalid for it)."""
    import dataclasses

    try:
        return dataclasses.replace(scene, observation=observation).digest()
    except ValueError:
        return None
