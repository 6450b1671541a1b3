"""``uarm-tui train``: Q-learning from scratch, or resumed from a saved table.

Every episode's randomness derives from (seed, episode number), and the table's
manifest carries the episode count, so a resumed run continues exactly where
an uninterrupted one would be. Outputs (``NAME.npz``, ``NAME.episodes.csv``,
``NAME.log``) are refused up front if they exist (unless ``--force``) or are
not regular files, streamed to temporary files while training, and committed
together at the end: everything is written and fsynced first, then three
renames (CSV, log, table). Ctrl-C stops after the current episode and still
saves all three, consistent (exit status 130); a second Ctrl-C quits at once,
leaving the previous files as they were (docs/reliability.md).
"""

from __future__ import annotations

import argparse
import contextlib
import re
from pathlib import Path
from typing import Any, Iterator

from uarm_tui.commands.common import (
    DEFAULT_TABLE_DIR,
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
from uarm_tui.learn.config import AGENTS
from uarm_tui.settings import Range

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
LOG_LEVELS = ("warning", "info", "debug")
RECORD_EVERY_RANGE = Range(1, 100_000_000)
ROLLING = 100  # episodes in the progress bar's rolling success rate

STOP_TEXT = {
    "stopping_rule": "stopping rule (success in the least actions, no exploration, after the minimum episodes)",
    "max_episodes": "maximum episodes reached",
    "episode_budget": "--episodes budget used",
    "interrupted": "interrupted (Ctrl-C); saved what was learnt",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train a Q-table by Q-learning (from scratch, or resume one with --table)",
        description="Train a Q-table until the report's stopping rule, --max-episodes or --episodes; "
        "save NAME.npz, NAME.episodes.csv and NAME.log in --out-dir; then run one greedy test episode.",
    )
    add_seed(p, "run seed: every episode's randomness derives from (seed, episode); default 0, or the resumed table's")
    add_config(p)
    p.add_argument("--table", type=Path, metavar="PATH", help="resume this table: the episode count and epsilon schedule continue")
    add_episodes(p, "episodes to run in this invocation (default: until a stop)")
    p.add_argument("--agent", choices=AGENTS, help="qlearning (default, or the resumed table's), or random: the report's benchmark, always exploring")
    p.add_argument("--out-dir", type=Path, default=DEFAULT_TABLE_DIR, metavar="DIR", help="where the table, CSV and log go (default saved_tables/)")
    p.add_argument("--name", metavar="NAME", help="output file stem (default seed<SEED>, or <agent>-seed<SEED>; when resuming: the table's stem)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--log-level", choices=LOG_LEVELS, default="info", help="run log detail; debug logs every Q update (default info)")
    g = p.add_argument_group("replays")
    g.add_argument("--replays-dir", type=Path, default=Path("replays"), metavar="DIR", help="where replays go (default replays/)")
    g.add_argument(
        "--record-every", type=number_type("--record-every", RECORD_EVERY_RANGE, True), metavar="N",
        help=f"also record every N-th episode; in {RECORD_EVERY_RANGE}",
    )
    g.add_argument("--no-replays", action="store_true", help="record no replays")
    add_output(p)
    add_learn_flags(p)
    add_max_actions(p)
    p.set_defaults(run=run)


def default_name(agent: str, seed: int, resumed: Path | None) -> str:
    if resumed is not None:
        return resumed.stem
    return f"seed{seed}" if agent == "qlearning" else f"{agent}-seed{seed}"


def check_name(name: str) -> str:
    if not NAME_PATTERN.fullmatch(name) or name.endswith(".npz"):
        raise UarmError(f"--name must be a plain file stem (letters, digits, '.', '_', '-'; no .npz), got {name!r}")
    return name


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import logging
    import os
    import sys
    import time

    from uarm_tui import __version__
    from uarm_tui.atomic import check_writable_target, ensure_dir
    from uarm_tui.commands.common import episode_json, print_json, resolve_episodes, resolve_run
    from uarm_tui.learn.records import RunRecords, csv_path, log_path, trace_updates
    from uarm_tui.learn.storage import make_manifest, prepare_table, table_checksum
    from uarm_tui.learn.trainer import INTERRUPTED, Progress, Trainer
    from uarm_tui.sim.env import PickPlaceEnv

    started = time.perf_counter()
    run_settings = resolve_run(args)
    scene, learn, seed, loaded = run_settings.scene, run_settings.learn, run_settings.seed, run_settings.loaded
    agent = args.agent or (loaded.agent if loaded else "qlearning")
    budget = resolve_episodes(args)
    every = None if args.record_every is None else check_flag("--record-every", args.record_every, RECORD_EVERY_RANGE, True)
    progress = Progress(**loaded.progress) if loaded else Progress()
    if progress.episodes >= learn.max_episodes:
        raise UarmError(
            f"already trained {progress.episodes} episodes, the maximum (raise --max-episodes to continue)", args.table
        )

    name = check_name(args.name or default_name(agent, seed, args.table))
    out_dir = ensure_dir(args.out_dir)
    table_file = out_dir / f"{name}.npz"
    outputs = (table_file, csv_path(table_file), log_path(table_file))
    for path in outputs:
        if path.is_dir():
            raise UarmError("is a directory; choose another --name", path)
        check_writable_target(path)  # a device, a dangling link: refused before any training
        if os.path.lexists(path) and not args.force:
            raise UarmError("already exists (pass --force to overwrite it, or choose another --name)", path)

    env = PickPlaceEnv(scene)
    table = None
    if loaded is not None:
        table = loaded.table
        table.q_init = learn.q_init  # rows not yet visited start at the (possibly new) initial value
    trainer = Trainer(env, learn, seed, agent, table=table, progress=progress)
    try:
        optimum = trainer.optimum  # before any training: the stopping rule needs it
    except UarmError as exc:
        raise UarmError(exc.problem, args.config or args.table) from None

    recorder = None
    if not args.no_replays:
        from uarm_tui.replay.recorder import ReplayRecorder

        recorder = ReplayRecorder(
            ensure_dir(args.replays_dir), scene=scene, learn=learn, seed=seed, agent=agent, every=every,
            checksum=lambda: table_checksum(trainer.table),
        )

    level = getattr(logging, args.log_level.upper())
    start_episode = progress.episodes
    successes_before = progress.successes
    steps_before = progress.steps
    leftovers = _leftovers(out_dir, outputs)  # before this run makes its own temporary files
    stop = _SigintLatch(quiet=args.json)
    prepared = None
    with stop:
        records = RunRecords(
            outputs[1], outputs[2], level, args.table if loaded else None, progress.episodes,
            previous_sha256=loaded.csv_sha256 if loaded else None,
        )
        log = records.logger
        show_bar = not (args.quiet or args.json) and sys.stderr.isatty()
        pause_at = _pause_episode()
        try:
            if leftovers:
                _warn(
                    f"uarm-tui: warning: {out_dir}: leftover temporary files of an interrupted save "
                    f"(never read; safe to delete): {', '.join(leftovers)}"
                )
            if records.previous_csv_missing:
                _warn(f"uarm-tui: warning: {csv_path(args.table)}: not found; the new episode CSV starts at episode {start_episode + 1}")
            if records.log.debug:
                trace_updates(trainer.agent, log)
            log.info("uarm-tui %s train: seed %d, agent %s, scene %s", __version__, seed, agent, scene.digest())
            log.info("learn settings: %s", learn.to_dict())
            log.info("optimum: %d actions %s, best return %+g", optimum.least_actions, list(optimum.actions), optimum.best_return)
            if loaded is not None:
                log.info("resumed %s at episode %d", args.table, start_episode)
            with _Bar(show_bar, trainer, budget) as bar:
                wants = None if recorder is None else (lambda k: recorder.wants(k, trainer.progress.first_success is not None))
                for r in trainer.episodes(budget, record=wants):
                    records.episode(r, trainer.progress)
                    if recorder is not None:
                        recorder.after_episode(trainer, r)
                    bar.update(r)
                    if pause_at == r.episode:
                        _test_pause(stop)
                    if stop.pressed and not trainer.stopping_rule(r):
                        trainer.stop_reason = INTERRUPTED
                        break
            stop_reason = trainer.stop_reason
            log.info(
                "stopped after episode %d: %s; %d successes in total, %d steps",
                progress.episodes, STOP_TEXT.get(stop_reason, stop_reason), progress.successes, progress.steps,
            )
            history = list(loaded.manifest.get("history", [])) if loaded else []
            history.append({
                "episodes": [start_episode + 1, progress.episodes], "seed": seed, "agent": agent,
                "learn": learn.to_dict(), "stop_reason": stop_reason, "package_version": __version__,
            })
            manifest = make_manifest(
                scene, learn, seed, agent, dataclasses.asdict(progress), stop_reason,
                stopped_by_rule=trainer.stopped_by_rule,
                optimum={"least_actions": optimum.least_actions, "best_return": optimum.best_return, "actions": list(optimum.actions)},
                history=history,
                episode_csv=records.csv.describe(),
            )
            log.info("saving table %s (%d visited states)", table_file, len(trainer.table))
            # The slow part first, interruptible: every file complete on disk under its temporary name.
            prepared = prepare_table(table_file, trainer.table, manifest)
            records.finish()
            # Then only renames, with a second Ctrl-C held back until they are done: CSV, log, table.
            # A crash in between can only leave a CSV ahead of its table, which a resume trims.
            with stop.deferred():
                csv_file, log_file = records.commit()
                prepared.commit()
        except BaseException:
            records.abort()
            if prepared is not None:
                prepared.discard()
            raise
        wall = time.perf_counter() - started
        if stop.pressed:
            _warn(
                f"uarm-tui: interrupted after episode {progress.episodes}: saved the table to {table_file}, "
                f"the episode CSV to {csv_file} and the run log to {log_file} "
                f"(resume with: uarm-tui train --table {table_file} --force)"
            )
        stop.raise_if_pending()  # a second Ctrl-C during the renames: quit now that they are done

    test = trainer.test_episode(record=recorder is not None)
    if recorder is not None:
        recorder.save(test, "test", episode=progress.episodes)

    run_episodes = progress.episodes - start_episode
    result = {
        "command": "train",
        "episodes": run_episodes,
        "successes": progress.successes - successes_before,
        "steps": progress.steps - steps_before,
        "total_episodes": progress.episodes,
        "total_successes": progress.successes,
        "first_episode": start_episode + 1,
        "stopped_by_rule": trainer.stopped_by_rule,
        "stop_reason": stop_reason,
        "wall_time": round(wall, 4),
        "seed": seed,
        "agent": agent,
        "table": str(table_file),
        "table_bytes": table_file.stat().st_size,
        "visited_states": len(trainer.table),
        "csv": str(csv_file),
        "log": str(log_file),
        "replays": [str(p) for p in recorder.saved] if recorder is not None else [],
        "first_success": progress.first_success,
        "first_optimal": progress.first_optimal,
        "optimum": {"least_actions": optimum.least_actions, "best_return": optimum.best_return},
        "test": episode_json(test),
    }
    if args.json:
        print_json(result)
    elif args.quiet:
        print(_one_line(result, test))
    else:
        _print_summary(result, test, args.replays_dir if recorder is not None else None)
    return 130 if stop.pressed else 0


def _warn(message: str) -> None:
    import sys

    print(message, file=sys.stderr, flush=True)


def _leftovers(directory: Path, outputs: tuple[Path, ...]) -> list[str]:
    """Temporary files that a killed save of these outputs left behind (pointed out,
    never deleted: another run may still own them)."""
    from uarm_tui.atomic import is_temporary

    prefixes = tuple(f".{o.name}" for o in outputs)
    try:
        return sorted(p.name for p in directory.iterdir() if is_temporary(p) and p.name.startswith(prefixes))
    except OSError:
        return []


# Test-only pause point: after episode UARM_TUI_PAUSE_AT_EPISODE, write the marker file
# (UARM_TUI_PAUSE_MARKER) and wait up to UARM_TUI_PAUSE_SECONDS, or until Ctrl-C, so a
# test can interrupt training at a known episode.
PAUSE_EPISODE_ENV = "UARM_TUI_PAUSE_AT_EPISODE"


def _pause_episode() -> int | None:
    import os

    value = os.environ.get(PAUSE_EPISODE_ENV, "")
    return int(value) if value.isdigit() else None


def _test_pause(stop: "_SigintLatch") -> None:
    import os
    import time

    from uarm_tui.atomic import PAUSE_MARKER_ENV, PAUSE_SECONDS_ENV

    marker = os.environ.get(PAUSE_MARKER_ENV)
    if marker:
        Path(marker).write_text("paused")
    deadline = time.monotonic() + float(os.environ.get(PAUSE_SECONDS_ENV, "30"))
    while not stop.pressed and time.monotonic() < deadline:
        time.sleep(0.01)


class _SigintLatch:
    """Ctrl-C during training: finish the current episode, save, then exit 130.

    A second Ctrl-C interrupts at once: the temporary files are removed and the
    files already saved stay as they were. Only inside :meth:`deferred` (the few
    renames that commit the CSV, the log and the table together) is it held back
    until the renames are done, so the three never disagree."""

    def __init__(self, quiet: bool = False) -> None:
        self.pressed = False
        self.quiet = quiet
        self._deferring = False
        self._pending = False
        self._old: Any = None

    def __enter__(self) -> "_SigintLatch":
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if not self.pressed:
            self.pressed = True
            if not self.quiet:
                _warn("uarm-tui: Ctrl-C: stopping after this episode and saving (Ctrl-C again quits at once, saving nothing)")
            return
        if self._deferring:
            self._pending = True
            return
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        """Hold a second Ctrl-C back (see :meth:`raise_if_pending`)."""
        self._deferring = True
        try:
            yield
        finally:
            self._deferring = False

    def raise_if_pending(self) -> None:
        if self._pending:
            self._pending = False
            raise KeyboardInterrupt

    def __exit__(self, *exc: Any) -> None:
        import signal

        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


class _Bar:
    """The rich progress bar on stderr: episode, rolling success rate, last reward
    and actions, epsilon, steps per second. A no-op when disabled."""

    def __init__(self, enabled: bool, trainer: Any, budget: int | None) -> None:
        self.enabled = enabled
        self.trainer = trainer
        remaining = trainer.config.max_episodes - trainer.progress.episodes
        self.total = min(remaining, budget) if budget is not None else remaining
        self.bar: Any = None

    def __enter__(self) -> "_Bar":
        if not self.enabled:
            return self
        import collections
        import time

        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.recent: collections.deque[bool] = collections.deque(maxlen=ROLLING)
        self.t0 = time.perf_counter()
        self.steps0 = self.trainer.progress.steps
        self.clock = time.perf_counter
        self.bar = Progress(
            TextColumn("episode {task.fields[episode]:>6}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("success {task.fields[rate]:>5.1%} (last {task.fields[window]})"),
            TextColumn("last {task.fields[reward]:>+5g} in {task.fields[actions]:>3} actions"),
            TextColumn("eps {task.fields[eps]:.4f}"),
            TextColumn("{task.fields[speed]:>7.0f} steps/s"),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self.bar.__enter__()
        self.task = self.bar.add_task(
            "train", total=self.total, episode=self.trainer.progress.episodes, rate=0.0, window=0,
            reward=0.0, actions=0, eps=self.trainer.next_epsilon(), speed=0.0,
        )
        return self

    def update(self, r: Any) -> None:
        if self.bar is None:
            return
        self.recent.append(r.success)
        elapsed = max(self.clock() - self.t0, 1e-9)
        self.bar.update(
            self.task, advance=1, episode=r.episode, rate=sum(self.recent) / len(self.recent), window=len(self.recent),
            reward=r.reward, actions=r.actions, eps=r.epsilon, speed=(self.trainer.progress.steps - self.steps0) / elapsed,
        )

    def __exit__(self, *exc: Any) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)


def _one_line(result: dict, test: Any) -> str:
    from uarm_tui.commands.common import episode_line

    return (
        f"{result['table']}: {result['total_episodes']} episodes ({result['stop_reason']}), "
        f"{result['total_successes']} successes, {result['wall_time']:.2f} s; {episode_line(test)}"
    )


def _print_summary(result: dict, test: Any, replays_dir: Path | None) -> None:
    from rich.console import Console
    from rich.table import Table

    from uarm_tui.commands.common import episode_line

    console = Console(highlight=False)
    t = Table(title="training summary", show_header=False, title_justify="left")
    t.add_column(style="bold")
    t.add_column()
    first, last = result["first_episode"], result["total_episodes"]
    t.add_row("episodes", f"{result['episodes']} this run (episodes {first} to {last}), {last} in total")
    t.add_row("successes", f"{result['successes']} this run, {result['total_successes']} in total")
    t.add_row("stopped by", STOP_TEXT.get(result["stop_reason"], str(result["stop_reason"])))
    t.add_row("first success", _episode_or_none(result["first_success"]))
    t.add_row("first optimal policy", _episode_or_none(result["first_optimal"]))
    opt = result["optimum"]
    t.add_row("optimum", f"{opt['least_actions']} actions, best return {opt['best_return']:+g}")
    speed = result["steps"] / result["wall_time"] if result["wall_time"] else 0.0
    t.add_row("steps", f"{result['steps']} this run ({speed:,.0f} per second of wall time)")
    t.add_row("wall time", f"{result['wall_time']:.2f} s")
    t.add_row("table", f"{result['table']} ({result['table_bytes'] / 1024:.1f} KiB, {result['visited_states']} states)")
    t.add_row("episode CSV", result["csv"])
    t.add_row("run log", result["log"])
    if replays_dir is not None:
        t.add_row("replays", f"{len(result['replays'])} in {replays_dir}")
    console.print(t)
    console.print(episode_line(test))


def _episode_or_none(k: int | None) -> str:
    return "none yet" if k is None else f"episode {k}"
