"""``uarm-tui train``: a learner from scratch, or resumed from a saved table.

Arguments and the order of a run; the run is :class:`uarm_tui.learn.run.TrainingRun` (docs/architecture.md).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from uarm_tui.commands.common import (
    add_actor_flags,
    add_config,
    add_episodes,
    add_learn_flags,
    add_max_actions,
    add_output,
    add_seed,
    check_flag,
    number_type,
)
from uarm_tui.commands.train_ray import host_actors  # light; here so a test can replace train.host_actors
from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import DEFAULT_FEATURE_LEARNER, DEFAULT_LEARNER, learner_names
from uarm_tui.learn.config import ASYNC
from uarm_tui.paths import REPLAY_DIR, TABLE_DIR
from uarm_tui.settings import Range

LOG_LEVELS = ("warning", "info", "debug")
RECORD_EVERY_RANGE = Range(1, 100_000_000)
ACTORS_PRESSED_TEXT = (
    "uarm-tui: Ctrl-C: finishing the actors' round and saving (Ctrl-C again quits at once, saving nothing)"
)

def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train a learner (a Q-table, or linear-q or dqn weights) from scratch, or resume one with --table",
        description="Train a learner (Q-learning by default) until the report's stopping rule, --max-episodes or --episodes; "
        "save NAME.npz, NAME.episodes.csv and NAME.log in --out-dir; then run one greedy test episode.",
    )
    add_seed(p, "run seed: every episode's randomness derives from (seed, episode); default 0, or the resumed table's")
    add_config(p)
    p.add_argument("--table", type=Path, metavar="PATH", help="resume this table: the episode count and epsilon schedule continue")
    add_episodes(p, "episodes to run in this invocation (default: until a stop); raises --max-episodes to fit them")
    p.add_argument("--agent", choices=learner_names(), metavar="AGENT", help=f"the learner, one of {', '.join(learner_names())} (default {DEFAULT_LEARNER}, {DEFAULT_FEATURE_LEARNER} with [scene] observation = \"features\", or the resumed table's); random is the report's benchmark")
    p.add_argument(
        "--out-dir", type=Path, metavar="DIR",
        help=f"where the table, CSV and log go (default {TABLE_DIR}/, or the folder of the --table it resumes)",
    )
    p.add_argument(
        "--name", metavar="NAME",
        help="stem of the output files and of the replays (NAME-ep01366-first-success.jsonl); default "
        "seed<SEED>, <agent>-seed<SEED> for another learner, <scene file stem>-seed<SEED> for a --config "
        "scene (fine-seed0), or the resumed table's stem; when that exists: the next free NAME-2, NAME-3, ...",
    )
    p.add_argument("--force", action="store_true", help="overwrite existing output files (resume a table in place)")
    p.add_argument("--log-level", choices=LOG_LEVELS, default="info", help="run log detail; debug logs every Q update (default info)")
    g = p.add_argument_group("replays")
    g.add_argument("--replays-dir", type=Path, default=REPLAY_DIR, metavar="DIR", help=f"where replays go (default {REPLAY_DIR}/)")
    g.add_argument(
        "--record-every", type=number_type("--record-every", RECORD_EVERY_RANGE, True), metavar="N",
        help=f"also record every N-th episode; in {RECORD_EVERY_RANGE}",
    )
    g.add_argument("--no-replays", action="store_true", help="record no replays")
    p.add_argument(
        "--qstar-every", type=number_type("--qstar-every", RECORD_EVERY_RANGE, True), metavar="N",
        help=f"every N episodes, write to NAME.optimum.csv whether the greedy policy is optimal and its largest "
        f"|Q - Q*| (Q* by value iteration over the exact model; costs seconds once); in {RECORD_EVERY_RANGE}",
    )
    add_output(p)
    add_learn_flags(p)
    add_actor_flags(p)
    add_max_actions(p)
    p.set_defaults(run=run)


@dataclasses.dataclass(frozen=True)
class TrainPlan:
    """What ``train`` resolved from its arguments, before anything runs."""

    settings: Any  # commands.run_settings.RunSettings: scene, learn, seed, learner, budget, the table's header
    loaded: Any  # the resumed storage.LoadedTable (loaded once the settings were worked out), or None
    every: int | None  # --record-every
    run: Any  # the learn.run.TrainingRun to execute
    paths: Any  # learn.outputs.OutputPaths
    name: str  # the run's name (--name, or after the scene and seed): its replays start with it


@dataclasses.dataclass(frozen=True)
class TrainOutcome:
    summary: Any  # learn.run.RunSummary
    recorder: Any  # replay.recorder.ReplayRecorder, or None (--no-replays)
    interrupted: bool


def run(args: argparse.Namespace) -> int:
    import time

    from uarm_tui.commands.train_output import report

    started = time.perf_counter()
    plan = resolve(args)
    try:  # the output name stays locked for the run's whole life: no other run writes it meanwhile
        if getattr(args, "ray", None) is None:
            return report(args, plan.paths, execute(args, plan, started))
        from uarm_tui.sweep.engine import stdout_to_stderr

        with stdout_to_stderr():  # Ray's own lines ("(raylet) A worker died ...") go to stderr: --json stays JSON
            outcome = execute(args, plan, started)
        return report(args, plan.paths, outcome)
    finally:
        plan.paths.release()


def resolve(args: argparse.Namespace) -> TrainPlan:
    """The settings (one pass), then the resumed table, the run and its output files;
    refuses bad input in one line."""
    from uarm_tui.commands.run_settings import load_resumed, resolve_settings
    from uarm_tui.commands.train_names import plan_names
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import make_env

    settings = resolve_settings(args)
    every = None if args.record_every is None else check_flag("--record-every", args.record_every, RECORD_EVERY_RANGE, True)
    if settings.table is not None and settings.table.episodes >= settings.learn.max_episodes:
        raise UarmError(f"already trained {settings.table.episodes:,} episodes, the maximum (raise --max-episodes or pass --episodes N)", args.table)
    loaded = load_resumed(settings)
    learn, seed, learner_name = settings.learn, settings.seed, settings.learner_name
    state = RunState(learn, seed, learner_name) if loaded is None else RunState.resume(loaded, learn, seed, learner_name)
    run_ = TrainingRun(make_env(settings.scene), state)
    host_actors(run_, getattr(args, "ray", None))
    name, paths = plan_names(args, settings)
    return TrainPlan(settings, loaded, every, run_, paths, name)


def execute(args: argparse.Namespace, plan: TrainPlan, started: float) -> TrainOutcome:
    """Solve the optimum, train to a stop with its files and replays, commit, test."""
    import logging
    import sys

    from uarm_tui.atomic import ensure_dir
    from uarm_tui.commands.solve_progress import SolverStatus
    from uarm_tui.commands.train_log import log_start
    from uarm_tui.commands.train_output import ProgressBar, warn
    from uarm_tui.learn.interrupt import SigintLatch
    from uarm_tui.learn.outputs import RunOutputs, resume_command

    run_, paths, loaded, scene, learn = plan.run, plan.paths, plan.loaded, plan.settings.scene, plan.settings.learn
    try:
        with SolverStatus(not (args.quiet or args.json) and sys.stderr.isatty(), "solving the optimum") as status:
            optimum = run_.solve(progress=status)  # before any training: the stopping rule needs it
    except UarmError as exc:
        raise UarmError(exc.problem, args.config or args.table) from None

    recorder = None
    if not args.no_replays:
        from uarm_tui.learn.storage import table_checksum
        from uarm_tui.replay.recorder import ReplayRecorder

        recorder = ReplayRecorder(
            ensure_dir(args.replays_dir), scene=scene, learn=learn, seed=run_.seed, agent=run_.learner_name, every=plan.every, name=plan.name,
            checksum=lambda: table_checksum(run_.values),
        )
    level = getattr(logging, args.log_level.upper())
    latch_ = SigintLatch(quiet=args.json)
    if learn.actors > 1:  # Ctrl-C finishes the round the actors have handed back
        latch_.pressed_text = ACTORS_PRESSED_TEXT
    with latch_ as latch:
        outputs = RunOutputs(
            paths, level, args.table if loaded else None, run_.start_episode, loaded.csv_sha256 if loaded else None,
            qstar_every=args.qstar_every, actor_column=learn.actors > 1,
        )
        try:
            log_start(args, plan.settings, run_, outputs, optimum)
            show_bar = not (args.quiet or args.json) and sys.stderr.isatty()
            numbered = not (learn.actors > 1 and learn.actor_mode == ASYNC)  # async: numbered as they arrive
            wants = None if recorder is None else (lambda k: recorder.wants(k, run_.progress.first_success is not None, numbered))
            with ProgressBar(show_bar, run_, plan.settings.budget) as bar:
                run_.observe(recorder, bar)
                summary = run_.execute(
                    plan.settings.budget, outputs=outputs, latch=latch, record=wants, record_test=recorder is not None, started=started,
                )
        except BaseException:
            outputs.abort()  # nothing half-written stays behind (a no-op once committed)
            raise
        if latch.pressed:
            warn(
                f"uarm-tui: interrupted after episode {run_.progress.episodes:,}: saved the table to {paths.table}, "
                f"the episode CSV to {paths.csv} and the run log to {paths.log} "
                f"(resume with: {resume_command(paths.table)})"
            )
        latch.raise_if_pending()  # a second Ctrl-C during the renames: quit now that they are done
    if recorder is not None:
        recorder.save(summary.test, "test", episode=run_.progress.episodes)
    return TrainOutcome(summary, recorder, latch.pressed)
