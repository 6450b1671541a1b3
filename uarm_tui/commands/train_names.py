"""A training run's output name and folder: ``--name`` checked, or made from the learner, seed and scene."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import TYPE_CHECKING

from uarm_tui.errors import UarmError
from uarm_tui.paths import TABLE_DIR

if TYPE_CHECKING:
    from uarm_tui.commands.run_settings import RunSettings
    from uarm_tui.learn.outputs import OutputPaths

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def check_name(name: str) -> str:
    if not NAME_PATTERN.fullmatch(name) or name.endswith(".npz"):
        raise UarmError(f"--name must be a plain file stem (letters, digits, '.', '_', '-'; no .npz), got {name!r}")
    return name


def default_name(learner_name: str, seed: int, resumed: Path | None, scene: str | None = None) -> str:
    from uarm_tui.learn.outputs import run_name

    return resumed.stem if resumed is not None else run_name(learner_name, seed, scene)


def plan_names(args: argparse.Namespace, settings: "RunSettings") -> tuple[str, "OutputPaths"]:
    """The run's name and its locked output paths (``--out-dir``, else the resumed
    table's folder, else the tables folder); warns when a taken name was passed over."""
    from uarm_tui.commands.scene_names import scene_name
    from uarm_tui.commands.train_output import warn
    from uarm_tui.learn.outputs import plan_outputs

    if args.name is not None:
        check_name(args.name)
    name = args.name or default_name(settings.learner_name, settings.seed, args.table, scene_name(settings.scene, args.config))
    out_dir = args.out_dir if args.out_dir is not None else (args.table.parent if args.table is not None else TABLE_DIR)
    paths = plan_outputs(out_dir, name, chosen=args.name is not None, force=args.force)
    if paths.passed_over is not None and not (args.quiet or args.json):
        warn(f"uarm-tui: {paths.passed_over}; this run writes {paths.table}, {paths.csv.name} and {paths.log.name}")
    return name, paths
