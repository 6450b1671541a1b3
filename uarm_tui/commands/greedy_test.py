"""``uarm-tui test``: load a table and run the greedy policy (the report's ``--test``).

Prints the report's fields: success, total steps, exploratory steps, total
reward. The default table is ``saved_tables/default.npz`` in the current
directory, else the copy shipped inside the package, so it works right after
``pip install``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from uarm_tui.commands.common import TEST_EPISODES_RANGE, add_config, add_episodes, add_output, add_seed, check_flag, number_type
from uarm_tui.learn.config import UNIT
from uarm_tui.numbers import signed
from uarm_tui.paths import REPLAY_DIR
from uarm_tui.width import say, two_column_rows

DEFAULT_RECORD = "-"  # sentinel: --record with no PATH


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "test",
        help="run the greedy policy of a saved table and print the result",
        description="Load a table and run greedy test episodes (no learning). Prints success, total steps, "
        "exploratory steps and total reward.",
    )
    p.add_argument(
        "--table", type=Path, metavar="PATH",
        help="table to test (default saved_tables/default.npz if present, else the packaged default table)",
    )
    add_seed(p, "seed of the exploratory choices when --epsilon > 0; default 0")
    add_config(p)
    add_episodes(p, "test episodes to run (default 1)", TEST_EPISODES_RANGE)
    p.add_argument(
        "--epsilon", type=number_type("--epsilon", UNIT, False), metavar="X",
        help=f"share of random actions during the test, in {UNIT} (default 0: purely greedy, ties to the lowest action)",
    )
    p.add_argument(
        "--record", nargs="?", const=DEFAULT_RECORD, metavar="PATH",
        help="save the (first) test episode as a replay (default: the first free replays/<table-stem>-test[-N].jsonl)",
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing --record file")
    from uarm_tui.commands.greedy_test_layouts import MAX_SAMPLED, layouts_arg
    from uarm_tui.commands.greedy_test_noise import MAX_NOISE_LEVELS, NOISE_RANGE, noise_levels
    from uarm_tui.settings import SEED_RANGE

    p.add_argument(
        "--layouts", nargs="?", const="all", type=layouts_arg, metavar="SET|N",
        help="run the greedy policy once from every start layout (random scenes) and report success (with its 95%% "
        "interval) and optimal rates, actions against the optimum's and the worst layouts; SET: all (default; a "
        "uniform scene's check sample), or the training or held-out part of the scene's [scene.layout] held_out split; "
        f"N (uniform scenes): N new layouts drawn with --layout-seed, each solved exactly, N in [1, {MAX_SAMPLED:,}]",
    )
    p.add_argument(
        "--layout-seed", type=number_type("--layout-seed", SEED_RANGE, True), metavar="S",
        help="with --layouts N: the seed the N layouts are drawn with (default 1; never the scene's "
        f"[scene.layout] split_seed, whose layouts are the check sample); an integer in {SEED_RANGE}",
    )
    p.add_argument(
        "--noise", type=noise_levels, metavar="MM[,MM...]",
        help="with --layouts N: also play each layout with the policy told the object MM millimetres from where it "
        "stands (a direction drawn per layout from --layout-seed) and report the success rate per level, e.g. "
        f"0,1,2,3,4,5; at most {MAX_NOISE_LEVELS} levels, each in {NOISE_RANGE}",
    )
    add_output(p)
    p.set_defaults(run=run)


@dataclasses.dataclass(frozen=True)
class GreedyTestPlan:
    """What ``test`` resolved from its arguments, before anything runs."""

    table_path: Path
    loaded: Any  # learn.storage.LoadedTable
    scene: Any
    learn: Any
    epsilon: float
    seed: int
    episodes: int
    record: tuple[Path, bool] | None  # where --record saves, and whether that is a stem to number


@dataclasses.dataclass(frozen=True)
class GreedyTestOutcome:
    results: list  # one EpisodeResult per test episode
    replay: Path | None


def run(args: argparse.Namespace) -> int:
    from uarm_tui.commands.greedy_test_sampled import refuse_flags_without_number

    refuse_flags_without_number(args)
    plan = resolve(args)
    if args.layouts is not None:
        from uarm_tui.commands.greedy_test_layouts import report_layouts

        return report_layouts(args, plan.table_path, plan.loaded, plan.scene, plan.learn)
    return report(args, plan, execute(plan, args.force))


def resolve(args: argparse.Namespace) -> GreedyTestPlan:
    """The table, scene, settings and flags; refuses bad input in one line."""
    from uarm_tui.commands.common import build_learn, build_scene, default_table, read_config, resolve_episodes, resolve_seed
    from uarm_tui.commands.scene_names import require_table_scene
    from uarm_tui.learn.storage import load_table

    file_scene, file_learn = read_config(args.config)
    table_path = args.table if args.table is not None else default_table()
    loaded = load_table(table_path)
    scene = build_scene(args, file_scene, loaded.scene)
    require_table_scene(loaded, scene, args.config, "test it without the [scene] overrides")
    learn = build_learn(args, file_learn, loaded.learn)  # validates the [learn] table; a test never learns
    epsilon = 0.0 if args.epsilon is None else check_flag("--epsilon", args.epsilon, UNIT, False)
    seed = resolve_seed(args, 0)
    n = resolve_episodes(args, TEST_EPISODES_RANGE) or 1
    record = None if args.layouts is not None else _record_path(args, table_path)
    return GreedyTestPlan(table_path, loaded, scene, learn, epsilon, seed, n, record)


def execute(plan: GreedyTestPlan, force: bool = False) -> GreedyTestOutcome:
    """The test episodes of the table's learner (no learning), and the first one's replay if asked."""
    import random

    from uarm_tui.learn.agents import make_agent
    from uarm_tui.learn.episode import run_episode
    from uarm_tui.learn.storage import table_checksum
    from uarm_tui.sim.factory import PickPlaceEnv

    loaded, epsilon = plan.loaded, plan.epsilon
    env = PickPlaceEnv(plan.scene)
    agent = make_agent(loaded.agent, loaded.values, plan.learn, env)  # env: what the learner reads of it (skip_blocked)
    greedy = epsilon == 0.0
    # several layouts (random or uniform): every test episode starts in the first, as train's greedy test
    # does (without it the layout was drawn by an unseeded generator, another each run); --layouts runs all
    first = 0 if len(env.layouts) > 1 else None
    results = []
    for k in range(1, plan.episodes + 1):
        rng = random.Random(_rng_seed(plan.seed, k))
        keep = plan.record is not None and k == 1
        results.append(run_episode(env, agent, 0 if greedy else k, epsilon, rng, learn=False, greedy=greedy, record=keep,
                                   layout=first))
    replay = None
    if plan.record is not None:
        trained = loaded.manifest["progress"]["episodes"]
        header_seed = loaded.seed if greedy else plan.seed  # a greedy test draws nothing: name the table's seed
        rng_seed = None if greedy else _rng_seed(plan.seed, 1)  # the recorded episode's generator, for --verify
        replay = _save_replay(
            *plan.record, results[0], plan.scene, plan.learn, header_seed, loaded.agent, trained,
            lambda: table_checksum(loaded.values), force, rng_seed,
        )
    return GreedyTestOutcome(results, replay)


def report(args: argparse.Namespace, plan: GreedyTestPlan, outcome: GreedyTestOutcome) -> int:
    """The report's fields: JSON, one line (--quiet) or a table."""
    from uarm_tui.commands.common import episode_json, episode_line, print_json

    results, replay, epsilon, n = outcome.results, outcome.replay, plan.epsilon, plan.episodes
    first = results[0]
    m = plan.loaded.manifest
    optimum = m.get("optimum") if isinstance(m.get("optimum"), dict) else None
    out: dict[str, Any] = {
        "command": "test",
        "table": str(plan.table_path),
        "trained_episodes": m["progress"]["episodes"],
        "seed": m["seed"],
        "epsilon": epsilon,
        **episode_json(first),
        "episodes": n,
        "successes": sum(r.success for r in results),
        "results": [episode_json(r) for r in results] if n > 1 else None,
        "least_actions": optimum.get("least_actions") if optimum else None,
        "replay": None if replay is None else str(replay),
    }
    if args.json:
        print_json(out)
        return 0
    what = "greedy test" if epsilon == 0.0 else f"test (epsilon {epsilon:g})"
    if args.quiet:
        say(episode_line(first, what) if n == 1 else _many_line(results, what))
        return 0
    from rich.console import Console
    from rich.table import Table

    console = Console(highlight=False)
    t = Table(title=f"{what} of {plan.table_path}", show_header=False, title_justify="left")
    t.add_column(style="bold")
    t.add_column()
    rows: list[tuple[str, str]] = []

    def add(label: str, value: str) -> None:
        rows.append((label, value))

    add("table", f"{m['progress']['episodes']:,} episodes trained, seed {m['seed']}, agent {m['agent']}")
    add("success", "yes" if first.success else "no" + (" (truncated)" if first.truncated else ""))
    add("total steps", str(first.actions) + (f" (the least possible is {out['least_actions']})" if optimum else ""))
    add("exploratory steps", str(first.explorations))
    add("total reward", signed(first.reward))
    if n > 1:
        add("all episodes", _many_line(results, what))
    if replay is not None:
        add("replay", str(replay))
    for label, value in two_column_rows(rows, console.width):  # a long path breaks after a /, never cut
        t.add_row(label, value)
    console.print(t)
    return 0


def _rng_seed(seed: int, k: int) -> str:
    """Seed string of test episode ``k``'s generator (recorded in its replay's header)."""
    return f"uarm-tui-test:{seed}:{k}"


def _many_line(results: list, what: str) -> str:
    wins = sum(r.success for r in results)
    mean = sum(r.reward for r in results) / len(results)
    return f"{what}: {wins}/{len(results)} episodes succeeded, mean reward {signed(float(f'{mean:.3g}'))}"


def _record_path(args: argparse.Namespace, table_path: Path) -> tuple[Path, bool] | None:
    """Where ``--record`` saves, and whether that is a stem to number (the default)."""
    from uarm_tui.errors import UarmError

    if args.record is None:
        return None
    import os

    from uarm_tui.atomic import check_writable_target

    if args.record == DEFAULT_RECORD:  # a fresh name: a default recording never touches an existing file
        return REPLAY_DIR / f"{table_path.stem}-test", True
    path = Path(args.record)
    if path.is_dir():
        raise UarmError("is a directory; give --record a file name", path)
    if os.path.lexists(path):
        check_writable_target(path)  # a device (/dev/full), a dangling link: refused, even with --force
    if os.path.lexists(path) and not args.force:
        raise UarmError("already exists (pass --force to overwrite it)", path)
    return path, False


def _save_replay(
    path: Path, numbered: bool, result: Any, scene: Any, learn: Any, seed: int, agent: str, trained: int, checksum: Any, force: bool,
    rng: str | None,
) -> Path:
    """The first test episode as a replay at ``path`` (refused if it exists, unless
    ``--force``), or, ``numbered`` (the default), at the first free ``PATH.jsonl``,
    ``PATH-2.jsonl``, ..."""
    from uarm_tui.atomic import ensure_dir
    from uarm_tui.replay.recorder import ReplayRecorder

    ensure_dir(path.parent)
    if numbered:
        recorder = ReplayRecorder(path.parent, scene=scene, learn=learn, seed=seed, agent=agent, checksum=checksum)
        return recorder.save(result, "test", episode=trained, rng=rng, stem=path.name)
    if force:  # the recorder never replaces a file; --force asks for exactly that
        from uarm_tui.replay.format import make_header, save_replay

        header = make_header(result, scene=scene, learn=learn, seed=seed, agent=agent, tag="test",
                             episode=trained, table_checksum=checksum(), rng=rng)
        return save_replay(path, header, result.steps, overwrite=True)
    recorder = ReplayRecorder(path.parent, scene=scene, learn=learn, seed=seed, agent=agent, checksum=checksum)
    return recorder.save(result, "test", episode=trained, path=path, rng=rng)
