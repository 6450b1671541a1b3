"""Flags and settings shared by ``train``, ``test`` and ``solve``.

Settings come, lowest priority first, from: the defaults, the table being
resumed or tested (its manifest), the ``--config`` TOML file, and the flags.
Every value is validated by the same code as the config file
(:func:`uarm_tui.settings.check_number` with the field's own range), so a flag
and a TOML key give the same one-line message. Kept free of heavy imports:
``register`` runs for ``uarm-tui --help``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import typing
from pathlib import Path
from typing import Any, Callable, Mapping

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.numbers import plural, signed
from uarm_tui.paths import DEFAULT_TABLE, PACKAGED_TABLE
from uarm_tui.settings import SEED_RANGE, Range, check_number, show_value

EPISODES_RANGE = Range(1, 100_000_000)  # train --episodes (as learn.max_episodes)
TEST_EPISODES_RANGE = Range(1, 100_000)  # test --episodes: results are kept for the JSON output

# LearnConfig field -> flag
LEARN_FLAGS = {
    "epsilon": "--epsilon",
    "epsilon_decay": "--epsilon-decay",
    "discount": "--discount",
    "learn_rate": "--learn-rate",
    "q_init": "--q-init",
    "max_episodes": "--max-episodes",
    "min_episodes": "--min-episodes",
    "planning_steps": "--planning-steps",
    "exploration_bonus": "--exploration-bonus",
    "priority_threshold": "--priority-threshold",
}
MAX_ACTIONS_FLAG = "--max-actions"
# SceneConfig.max_actions's range, repeated here because importing the simulator
# would slow ``uarm-tui --help``; a test checks that the two agree.
MAX_ACTIONS_RANGE = Range(1, 100_000)


def _field(cls: type, name: str) -> dataclasses.Field:
    return {f.name: f for f in dataclasses.fields(cls)}[name]


def _is_int(cls: type, name: str) -> bool:
    return typing.get_type_hints(cls)[name] is int


def number_type(flag: str, valid: Range | None, integer: bool) -> Callable[[str], Any]:
    """An argparse ``type`` that parses and range-checks a flag, so a bad value is
    refused while parsing with the valid range in the message:
    ``argument --seed: must be an integer in [0, 4294967295], got 'abc'``."""

    def parse(text: str) -> Any:
        try:
            value: Any = int(text, 10) if integer else float(text)
        except ValueError:
            kind = "an integer" if integer else "a number"
            where = "" if valid is None else (f" in {valid}" if valid.lo is not None and valid.hi is not None else f" {valid}")
            raise argparse.ArgumentTypeError(f"must be {kind}{where}, got {show_value(text)}") from None
        try:
            return check_number(flag, value, valid, integer, None)
        except UarmError as exc:
            raise argparse.ArgumentTypeError(exc.problem.removeprefix(f"{flag} ")) from None

    parse.__name__ = "integer" if integer else "number"
    parse.flag, parse.valid, parse.integer = flag, valid, integer  # type: ignore[attr-defined]  # for the tests and docs
    return parse


def add_seed(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--seed", type=number_type("--seed", SEED_RANGE, True), metavar="N", help=f"{what}; an integer in {SEED_RANGE}")


def add_episodes(p: argparse.ArgumentParser, what: str, valid: Range = EPISODES_RANGE) -> None:
    p.add_argument("--episodes", type=number_type("--episodes", valid, True), metavar="N", help=f"{what}; in {valid}")


def add_config(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config", type=Path, metavar="FILE.toml",
        help="settings file with [scene] and [learn] tables (unknown tables or keys are errors); flags override it",
    )


def add_output(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quiet", action="store_true", help="print only a one-line result (no progress bar, no table)")
    g.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of human output")


def add_max_actions(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        MAX_ACTIONS_FLAG, type=number_type(MAX_ACTIONS_FLAG, MAX_ACTIONS_RANGE, True), metavar="N",
        help=f"actions before an episode is truncated (scene.max_actions, default 100); in {MAX_ACTIONS_RANGE}",
    )


def add_learn_flags(p: argparse.ArgumentParser, fields: tuple[str, ...] = tuple(LEARN_FLAGS)) -> None:
    """One flag per learning setting, its help taken from the setting's own doc and range."""
    g = p.add_argument_group("learning settings (override the [learn] table; default shown)")
    for name in fields:
        f = _field(LearnConfig, name)
        integer = _is_int(LearnConfig, name)
        rng = f.metadata.get("range")
        doc = f.metadata["doc"]
        default = "" if "default" in doc else f" (default {f.default:g})"
        g.add_argument(
            LEARN_FLAGS[name], dest=name, type=number_type(LEARN_FLAGS[name], rng, integer), metavar="N" if integer else "X",
            help=f"{doc}; in {rng}{default}",
        )


ACTOR_FLAGS = {"actors": "--actors", "publish_every": "--publish-every"}  # numeric actor settings -> flag


def add_actor_flags(p: argparse.ArgumentParser, ray: bool = True) -> None:
    """Parallel actors for one run ([learn] actors, publish_every, actor_mode, actor_epsilon; docs/training.md)."""
    g = p.add_argument_group("parallel actors (override [learn]; docs/training.md)")
    for name, flag in ACTOR_FLAGS.items():
        f = _field(LearnConfig, name)
        rng = f.metadata.get("range")
        g.add_argument(flag, dest=name, type=number_type(flag, rng, True), metavar="N", help=f"{f.metadata['doc']}; in {rng} (default {f.default})")
    g.add_argument(
        "--async", dest="actors_async", action="store_true",
        help="actors never wait for each other or for a round: faster, but no two runs are the same ([learn] actor_mode = \"async\")",
    )
    g.add_argument(
        "--hogwild", dest="actors_hogwild", action="store_true",
        help="actor-learners: each process plays and learns into one shared table, no central learner "
        "(Mnih et al. 2016; tabular learners; fastest, no two runs with --actors 2+ are the same) ([learn] actor_mode = \"hogwild\")",
    )
    g.add_argument(
        "--actor-epsilon", choices=("shared", "ape-x", "a3c"), dest="actor_epsilon",
        help="shared: every actor explores at the schedule's epsilon (default); ape-x: actor i of N at epsilon^(1 + 7i/(N-1)); "
        "a3c: actor i's schedule ends at its own floor (epsilon times 0.1, 0.01 or 0.5)",
    )
    if ray:
        g.add_argument(
            "--ray", nargs="?", const="local", metavar="ADDRESS",
            help="run the actors as Ray actors: on a new local Ray (no ADDRESS), a running cluster (auto) or ray://HOST:PORT; "
            "the learner stays in this process (needs the [ray] extra)",
        )


def actor_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The actor flags given (:func:`add_actor_flags`), as ``[learn]`` keys and values."""
    out = {name: getattr(args, name) for name in ACTOR_FLAGS if getattr(args, name, None) is not None}
    if getattr(args, "actors_async", False) and getattr(args, "actors_hogwild", False):
        raise UarmError("--async and --hogwild are two actor modes: give one")
    if getattr(args, "actors_async", False):
        out["actor_mode"] = "async"
    if getattr(args, "actors_hogwild", False):
        out["actor_mode"] = "hogwild"
    if getattr(args, "actor_epsilon", None) is not None:
        out["actor_epsilon"] = args.actor_epsilon
    return out


def check_flag(flag: str, value: Any, valid: Range | None, integer: bool) -> Any:
    """Validate one flag value like a config key: ``--epsilon must be in [0, 1], got 2.0``."""
    return check_number(flag, value, valid, integer, None)


def read_config(path: Path | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """The ``[scene]`` and ``[learn]`` tables of a config file (empty if none).
    Other known tables (``[robot]``) are read by their own commands; an unknown
    table, or a key outside any table, is refused naming it."""
    if path is None:
        return {}, {}
    import uarm_tui.sim.config  # noqa: F401  (registers [scene], so a misplaced key can be placed)
    from uarm_tui.settings import check_tables, read_toml

    data = read_toml(path)
    check_tables(data, path)
    tables = []
    for name in ("scene", "learn"):
        table = data.get(name, {})
        if not isinstance(table, Mapping):
            raise UarmError(f"{name} must be a table ([{name}])", path)
        tables.append(dict(table))
    return tables[0], tables[1]


def build_scene(args: argparse.Namespace, file_scene: Mapping[str, Any], base: Any = None) -> Any:
    """The scene: the config file's [scene] (over the defaults) if it has one,
    else ``base`` (the table's scene) or the defaults; then ``--max-actions``."""
    from uarm_tui.sim.config import SceneConfig
    from uarm_tui.sim.factory import scene_from_mapping

    if file_scene:
        scene = scene_from_mapping(file_scene, str(args.config))
    else:
        scene = base if base is not None else SceneConfig()
    value = getattr(args, "max_actions", None)
    if value is not None:
        f = _field(SceneConfig, "max_actions")
        scene = dataclasses.replace(scene, max_actions=check_flag(MAX_ACTIONS_FLAG, value, f.metadata["range"], True))
    return scene


def build_learn(
    args: argparse.Namespace, file_learn: Mapping[str, Any], base: LearnConfig | None = None, at_least: int = 0
) -> LearnConfig:
    """The learning settings: ``base`` (defaults or the table's), then the file's [learn] keys, then the flags.
    ``at_least`` raises ``max_episodes`` to it: ``train --episodes N`` asks for N more episodes."""
    from uarm_tui.settings import build, to_mapping

    values = (base or LearnConfig()).to_dict()
    if file_learn:
        parsed = to_mapping(build(LearnConfig, file_learn, str(args.config), prefix="learn."))  # validates each key
        values.update({k: parsed[k] for k in file_learn})
    for name, flag in {**LEARN_FLAGS, **ACTOR_FLAGS}.items():
        value = getattr(args, name, None)
        if value is not None:
            f = _field(LearnConfig, name)
            values[name] = check_flag(flag, value, f.metadata.get("range"), _is_int(LearnConfig, name))
    values.update({k: v for k, v in actor_settings(args).items() if k not in ACTOR_FLAGS})  # --async, --actor-epsilon
    values["max_episodes"] = max(values["max_episodes"], at_least)
    asked_min = getattr(args, "min_episodes", None) is not None or "min_episodes" in file_learn
    if asked_min and values["min_episodes"] > values["max_episodes"]:
        # asked for explicitly, a minimum above the cap means the stopping rule can never fire
        where = "--min-episodes" if getattr(args, "min_episodes", None) is not None else args.config
        raise UarmError(
            f"learn.min_episodes ({values['min_episodes']:,}) is above learn.max_episodes ({values['max_episodes']:,}): "
            "the stopping rule could never fire (raise --max-episodes, or pass --episodes N)",
            where,
        )
    return build(LearnConfig, values, str(args.config) if args.config else None, prefix="learn.")


@dataclasses.dataclass(frozen=True)
class RunSettings:
    """What a run that may continue a saved table starts from."""

    scene: Any
    learn: LearnConfig
    seed: int
    loaded: Any  # a storage.LoadedTable, or None for a new table


def resolve_run(args: argparse.Namespace) -> RunSettings:
    """Defaults < the table's manifest (``--table``) < ``--config`` < flags; a table
    made for another scene than the one asked for is refused."""
    from uarm_tui.learn.storage import load_table

    file_scene, file_learn = read_config(args.config)
    loaded = load_table(args.table) if args.table is not None else None
    scene = build_scene(args, file_scene, loaded.scene if loaded else None)
    scene = with_learner_view(scene, getattr(args, "agent", None), "observation" in file_scene or loaded is not None)
    if loaded is not None:
        from uarm_tui.commands.scene_names import require_table_scene

        require_table_scene(loaded, scene, args.config, "drop the [scene]/--max-actions overrides or train a new table")
    done = int(loaded.progress["episodes"]) if loaded else 0
    budget = resolve_episodes(args) if getattr(args, "episodes", None) is not None else 0
    learn = build_learn(args, file_learn, loaded.learn if loaded else None, at_least=done + (budget or 0))
    return RunSettings(scene, learn, resolve_seed(args, loaded.seed if loaded else 0), loaded)


def with_learner_view(scene: SceneConfig, agent: str | None, chosen: bool) -> SceneConfig:
    """``--agent linear-q``/``dqn`` on a scene whose ``observation`` nobody chose (no
    ``[scene] observation`` in the file, no table) gets the feature view those
    learners read, so ``train --agent dqn`` works on the default scene; a view
    chosen explicitly is kept (and a learner that cannot read it is refused later)."""
    from uarm_tui.learn.agents import function_learners

    if agent in function_learners() and not chosen and not scene.features:
        return dataclasses.replace(scene, observation="features")
    return scene


def resolve_seed(args: argparse.Namespace, default: int = 0) -> int:
    if args.seed is None:
        return default
    return check_flag("--seed", args.seed, SEED_RANGE, True)


def resolve_episodes(args: argparse.Namespace, valid: Range = EPISODES_RANGE) -> int | None:
    if args.episodes is None:
        return None
    return check_flag("--episodes", args.episodes, valid, True)


def default_table() -> Path:
    """``saved_tables/default.npz`` in the current directory if present, else the packaged copy."""
    if DEFAULT_TABLE.is_file():
        return DEFAULT_TABLE
    from importlib.resources import files

    return Path(str(files("uarm_tui") / PACKAGED_TABLE))


def print_json(obj: Mapping[str, Any]) -> None:
    """The one JSON object of ``--json`` output, its floats rounded for people (``numbers.for_json``)."""
    from uarm_tui.numbers import for_json

    sys.stdout.write(json.dumps(for_json(obj), sort_keys=False, allow_nan=False) + "\n")
    sys.stdout.flush()


def episode_json(r: Any) -> dict[str, Any]:
    """The report's test fields of an episode."""
    return {
        "success": bool(r.success),
        "steps": int(r.actions),
        "reward": float(r.reward),
        "explorations": int(r.explorations),
        "rule": int(r.rule),
        "truncated": bool(r.truncated),
    }


def episode_line(r: Any, what: str = "greedy test") -> str:
    return (
        f"{what}: {r.outcome}, {plural(r.actions, 'step')} ({r.explorations:,} exploratory), "
        f"total reward {signed(r.reward)}"
    )



def not_terminals() -> list[str]:
    """Which of stdin, stdout and stderr are not a terminal (the dashboard needs all
    three: it reads keys on stdin and Textual draws on stderr)."""

    def is_tty(stream: Any) -> bool:
        try:
            return stream is not None and stream.isatty()
        except (AttributeError, ValueError):  # replaced or closed streams
            return False

    return [name for name, stream in (("stdin", sys.stdin), ("stdout", sys.stdout), ("stderr", sys.stderr)) if not is_tty(stream)]
