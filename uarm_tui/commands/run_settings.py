"""The settings of a run that may continue a saved table, worked out in one pass.

Lowest priority first: the defaults, the resumed table's manifest, ``--config``, the flags.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uarm_tui.commands.common import build_learn, build_scene, read_config, resolve_episodes, resolve_seed
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig

if TYPE_CHECKING:
    from uarm_tui.learn.storage import LoadedTable, TableHeader

SceneConfig = Any  # sim.config.SceneConfig: not imported, even for type checkers (``uarm-tui --help`` stays light)


@dataclasses.dataclass(frozen=True)
class RunSettings:
    """Everything a run starts from but the table's values (loaded afterwards: :func:`load_resumed`)."""

    scene: SceneConfig
    learn: LearnConfig
    seed: int
    learner_name: str
    budget: int | None  # --episodes: this invocation's episodes (None: until a stop)
    table: TableHeader | None  # the table it resumes (None: a new one)
    view_chosen: bool  # was the observation chosen (a [scene] observation key, or a table)?


def read_header(path: Path) -> TableHeader:
    """A table's manifest, its scene and its learning settings, each checked; no array is read."""
    from uarm_tui.learn.config import learn_from_mapping
    from uarm_tui.learn.storage import TableHeader, load_manifest

    manifest, scene = load_manifest(path)
    return TableHeader(manifest=manifest, path=Path(path), scene=scene, learn=learn_from_mapping(manifest["learn"], f"{path}: manifest"))


def resolve_settings(args: argparse.Namespace) -> RunSettings:
    """Defaults < the table's manifest (``--table``) < ``--config`` < flags, in one
    pass; a table made for another scene than the one asked for is refused."""
    from uarm_tui.learn.agents import default_learner

    file_scene, file_learn = read_config(args.config)
    table = read_header(args.table) if args.table is not None else None
    scene = build_scene(args, file_scene, table.scene if table else None)
    view_chosen = "observation" in file_scene or table is not None
    scene = with_learner_view(scene, getattr(args, "agent", None), view_chosen)
    if table is not None:
        from uarm_tui.commands.scene_names import require_table_scene

        require_table_scene(table, scene, args.config, "drop the [scene]/--max-actions overrides or train a new table")
    budget = resolve_episodes(args) if getattr(args, "episodes", None) is not None else None
    done = table.episodes if table else 0
    learn = build_learn(args, file_learn, table.learn if table else None, at_least=done + (budget or 0))
    seed = resolve_seed(args, table.seed if table else 0)
    learner_name = getattr(args, "agent", None) or (table.learner_name if table else default_learner(scene.features))
    return RunSettings(scene, learn, seed, learner_name, budget, table, view_chosen)


def load_resumed(settings: RunSettings) -> "LoadedTable | None":
    """The resumed table itself (its values), once the settings are worked out;
    refused if the file changed since its manifest was read."""
    if settings.table is None:
        return None
    from uarm_tui.learn.storage import load_table

    loaded = load_table(settings.table.path)
    if loaded.manifest != settings.table.manifest:
        raise UarmError("changed while it was being read (another process saved it?): try again", settings.table.path)
    return loaded


def with_learner_view(scene: SceneConfig, agent: str | None, chosen: bool) -> SceneConfig:
    """``--agent linear-q``/``dqn`` on a scene whose ``observation`` nobody chose gets
    the feature view those learners read; a view chosen explicitly is kept."""
    from uarm_tui.learn.agents import function_learners

    if agent in function_learners() and not chosen and not scene.features:
        return dataclasses.replace(scene, observation="features")
    return scene
