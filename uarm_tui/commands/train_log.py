"""What ``train`` says before its first episode: warnings on stderr and the run log's opening lines."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from uarm_tui.commands.run_settings import RunSettings


def log_start(args: argparse.Namespace, settings: "RunSettings", run_: Any, outputs: Any, optimum: Any) -> None:
    """Warn of leftovers and a missing previous CSV; log the version, the settings asked
    for, the actors, the optimum and where a resumed run starts (``run_``: the
    ``learn.run.TrainingRun``, whose ``learn`` a resumed function learner changes)."""
    from uarm_tui import __version__
    from uarm_tui.commands.train_output import warn
    from uarm_tui.learn.episode_log import trace_updates

    paths, learn, log = outputs.paths, settings.learn, outputs.logger
    if outputs.leftovers:
        warn(
            f"uarm-tui: warning: {paths.table.parent}: leftover temporary files of an interrupted save "
            f"(never read; safe to delete): {', '.join(outputs.leftovers)}"
        )
    if outputs.files.previous_csv_missing:
        warn(f"uarm-tui: warning: {paths.csv}: previous CSV not found; the new one starts at episode {run_.start_episode + 1:,}")
    if outputs.files.log.debug:
        trace_updates(run_.learner, log)
    log.info("uarm-tui %s train: seed %d, agent %s, scene %s", __version__, run_.seed, run_.learner_name, settings.scene.digest())
    log.info("learn settings: %s", learn.to_dict())
    if learn.actors > 1:
        log.info(
            "%d actors (%s), %s mode, %d episodes each between publications, %s exploration",
            learn.actors, "Ray" if getattr(args, "ray", None) else "local processes", learn.actor_mode,
            learn.publish_every, learn.actor_epsilon,
        )
    log.info("optimum: %d actions %s, best return %+g", optimum.least_actions, list(optimum.actions), optimum.best_return)
    if settings.table is not None:
        log.info("resumed %s at episode %d", args.table, run_.start_episode)
        if run_.learn.network != learn.network:
            log.info("a resumed %s explores by epsilon alone: which pairs were tried is not saved", run_.learner_name)
