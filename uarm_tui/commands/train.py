"""``uarm-tui train``: Q-learning from scratch, or resumed from a saved table.

Only arguments and printing live here; the run itself (outputs, the Ctrl-C
latch, the commit order, the summary) is :class:`uarm_tui.learn.run.TrainingRun`.
Every episode's randomness derives from (seed, episode number) and the table's
manifest carries the episode count, so a resumed run continues exactly where an
uninterrupted one would be (docs/training.md, docs/reliability.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import re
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
from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import DEFAULT_FEATURE_LEARNER, DEFAULT_LEARNER, default_learner, learner_names
from uarm_tui.paths import REPLAY_DIR, TABLE_DIR
from uarm_tui.settings import Range

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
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


def default_name(agent: str, seed: int, resumed: Path | None, scene: str | None = None) -> str:
    from uarm_tui.learn.outputs import run_name

    return resumed.stem if resumed is not None else run_name(agent, seed, scene)


def host_actors(run_: Any, ray: str | None) -> None:
    """``--ray [ADDRESS]``: the run's actors become Ray actors (refused without actors, or without Ray)."""
    if ray is None:
        return
    if run_.learn.actor_mode == "hogwild":  # actor-learners around a parameter server (--actors 1 too)
        from uarm_tui.learn.actors.ray_hogwild import host_on_ray

        host_on_ray(run_, ray)
        return
    if run_.learn.actors < 2:
        raise UarmError("--ray runs the actors on Ray: give --actors 2 or more (or [learn] actors)")
    from uarm_tui.learn.actors.ray_actors import ray_pool

    run_.host_actors(ray_pool(ray))


def check_name(name: str) -> str:
    if not NAME_PATTERN.fullmatch(name) or name.endswith(".npz"):
        raise UarmError(f"--name must be a plain file stem (letters, digits, '.', '_', '-'; no .npz), got {name!r}")
    return name


@dataclasses.dataclass(frozen=True)
class TrainPlan:
    """What ``train`` resolved from its arguments, before anything runs."""

    settings: Any  # commands.common.RunSettings: scene, learn, seed, loaded table
    budget: int | None  # --episodes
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

    started = time.perf_counter()
    plan = resolve(args)
    try:  # the output name stays locked for the run's whole life: no other run writes it meanwhile
        if getattr(args, "ray", None) is None:
            return report(args, plan, execute(args, plan, started))
        from uarm_tui.sweep.engine import stdout_to_stderr

        with stdout_to_stderr():  # Ray's own lines ("(raylet) A worker died ...") go to stderr: --json stays JSON
            outcome = execute(args, plan, started)
        return report(args, plan, outcome)
    finally:
        plan.paths.release()


def resolve(args: argparse.Namespace) -> TrainPlan:
    """Settings, the run (new or resumed) and its output files; refuses bad input in one line."""
    from uarm_tui.commands.common import resolve_episodes, resolve_run
    from uarm_tui.commands.scene_names import scene_name
    from uarm_tui.commands.train_output import warn
    from uarm_tui.learn.outputs import plan_outputs
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import make_env

    settings = resolve_run(args)
    learn, loaded = settings.learn, settings.loaded
    budget = resolve_episodes(args)
    every = None if args.record_every is None else check_flag("--record-every", args.record_every, RECORD_EVERY_RANGE, True)
    env = make_env(settings.scene)
    if loaded is not None:
        if loaded.progress["episodes"] >= learn.max_episodes:
            raise UarmError(f"already trained {loaded.progress['episodes']:,} episodes, the maximum (raise --max-episodes or pass --episodes N)", args.table)
        state = RunState.resume(loaded, learn, seed=settings.seed, agent=args.agent)
    else:
        state = RunState(learn, settings.seed, args.agent or default_learner(settings.scene.features))
    run_ = TrainingRun(env, state)
    host_actors(run_, getattr(args, "ray", None))
    if args.name is not None:
        check_name(args.name)
    name = args.name or default_name(run_.agent, run_.seed, args.table, scene_name(settings.scene, args.config))
    out_dir = args.out_dir if args.out_dir is not None else (args.table.parent if args.table is not None else TABLE_DIR)
    paths = plan_outputs(out_dir, name, chosen=args.name is not None, force=args.force)
    if paths.passed_over is not None and not (args.quiet or args.json):
        warn(f"uarm-tui: {paths.passed_over}; this run writes {paths.table}, {paths.csv.name} and {paths.log.name}")
    return TrainPlan(settings, budget, every, run_, paths, name)


def execute(args: argparse.Namespace, plan: TrainPlan, started: float) -> TrainOutcome:
    """Solve the optimum, train to a stop with its files and replays, commit, test."""
    import logging
    import sys

    from uarm_tui import __version__
    from uarm_tui.atomic import ensure_dir
    from uarm_tui.commands.solve_progress import SolverStatus
    from uarm_tui.commands.train_output import ProgressBar, warn
    from uarm_tui.learn.episode_log import trace_updates
    from uarm_tui.learn.interrupt import SigintLatch
    from uarm_tui.learn.outputs import RunOutputs, resume_command

    run_, paths, loaded, scene, learn = plan.run, plan.paths, plan.settings.loaded, plan.settings.scene, plan.settings.learn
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
            ensure_dir(args.replays_dir), scene=scene, learn=learn, seed=run_.seed, agent=run_.agent, every=plan.every, name=plan.name,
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
            log = outputs.logger
            if outputs.leftovers:
                warn(
                    f"uarm-tui: warning: {paths.table.parent}: leftover temporary files of an interrupted save "
                    f"(never read; safe to delete): {', '.join(outputs.leftovers)}"
                )
            if outputs.files.previous_csv_missing:
                warn(f"uarm-tui: warning: {paths.csv}: previous CSV not found; the new one starts at episode {run_.start_episode + 1:,}")
            if outputs.files.log.debug:
                trace_updates(run_.learner, log)
            log.info("uarm-tui %s train: seed %d, agent %s, scene %s", __version__, run_.seed, run_.agent, scene.digest())
            log.info("learn settings: %s", learn.to_dict())
            if learn.actors > 1:
                log.info(
                    "%d actors (%s), %s mode, %d episodes each between publications, %s exploration",
                    learn.actors, "Ray" if getattr(args, "ray", None) else "local processes", learn.actor_mode,
                    learn.publish_every, learn.actor_epsilon,
                )
            log.info("optimum: %d actions %s, best return %+g", optimum.least_actions, list(optimum.actions), optimum.best_return)
            if loaded is not None:
                log.info("resumed %s at episode %d", args.table, run_.start_episode)
                if run_.learn.network != learn.network:
                    log.info("a resumed %s explores by epsilon alone: which pairs were tried is not saved", run_.agent)
            show_bar = not (args.quiet or args.json) and sys.stderr.isatty()
            wants = None if recorder is None else (lambda k: recorder.wants(k, run_.progress.first_success is not None))
            with ProgressBar(show_bar, run_, plan.budget) as bar:
                run_.observe(recorder, bar)
                summary = run_.execute(
                    plan.budget, outputs=outputs, latch=latch, record=wants, record_test=recorder is not None, started=started,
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


def report(args: argparse.Namespace, plan: TrainPlan, outcome: TrainOutcome) -> int:
    """The summary (table, JSON or one line) and the exit status (130 after Ctrl-C)."""
    from uarm_tui.commands.common import print_json
    from uarm_tui.commands.train_output import print_summary, result_json

    recorder = outcome.recorder
    result = result_json(outcome.summary, plan.paths, [] if recorder is None else recorder.saved)
    if args.json:
        print_json(result)
    else:
        print_summary(result, outcome.summary.test, args.replays_dir if recorder is not None else None, quiet=args.quiet)
    return 130 if outcome.interrupted else 0
