"""A sweep file and the grid of runs it expands to.

The file is TOML with three kinds of tables (docs/sweeps.md)::

    [sweep]                       # the axes that are not settings
    agents = ["qlearning", "sarsa"]
    seeds = "0-29"                # a list, a range "A-B", or both: "0-9,20"
    episodes = 3000               # optional: a budget per run (train --episodes)
    scenes = ["scenes/wide.toml"] # optional: scene files, relative to this file

    [learn]                       # a list is an axis, a single value is fixed
    epsilon = [0.1, 0.3]

    [scene]                       # the base of the [scenes.NAME] variants
    max_actions = 100

    [scenes.tall-bin]             # a scene variant: keys over [scene]
    bin = { height = 0.1 }

A run's key is a hash of everything that decides its result (agent, seed,
scene digest, the complete learning settings, the budget), never of its
position in the grid, so the same run has the same key in any sweep: that is
what makes a results file resumable.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from uarm_tui.errors import UarmError
from uarm_tui.settings import SEED_RANGE, Range, check_number, read_toml, show_key, show_value

TABLES = ("sweep", "learn", "scene", "scenes")
SWEEP_KEYS = ("agents", "seeds", "episodes", "scenes")
# What a plan can expand and check in seconds (a run takes about 20 us to expand, a scene
# or a combination of [learn] settings about 1-3 ms to check): counted before anything is built.
MAX_RUNS = 100_000  # runs in a grid, and seeds in a seed list (1,000,000 took 32 s and 385 MB)
MAX_SCENES = 1_000  # scenes: files and [scenes.NAME] variants (10,000 took 28 s)
MAX_SETTINGS = 2_000  # combinations of the [learn] lists
MAX_SEED_TEXT = 100_000  # characters of a seed spec ("0-9,20,...")
EPISODES_RANGE = Range(1, 100_000_000)
DEFAULT_SCENE = "default"
KEY_LENGTH = 16


@dataclasses.dataclass(frozen=True)
class Run:
    """One training run of a sweep: plain data, so it pickles to a worker or a Ray task."""

    key: str
    agent: str
    seed: int
    scene_name: str
    scene: Mapping[str, Any]  # the complete [scene] mapping (scene_from_mapping rebuilds it)
    scene_digest: str
    learn: Mapping[str, Any]  # the complete learning settings (learn_from_mapping rebuilds them)
    budget: int | None = None
    save_to: str | None = None  # --keep-tables: DIR/NAME.npz
    keep_curves: bool = False


@dataclasses.dataclass(frozen=True)
class Plan:
    """The expanded grid and the axes it came from (for --dry-run)."""

    runs: tuple[Run, ...]
    axes: Mapping[str, tuple[Any, ...]]  # axis name -> its values, in grid order
    source: str | None = None


def run_key(agent: str, seed: int, scene_digest: str, learn: Mapping[str, Any], budget: int | None) -> str:
    """The stable key of a run: a hash of every input that decides its result."""
    blob = json.dumps(
        {"agent": agent, "seed": seed, "scene": scene_digest, "learn": dict(learn), "budget": budget},
        sort_keys=True, allow_nan=False,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:KEY_LENGTH]


def parse_seeds(value: Any, where: str | None = None, name: str = "sweep.seeds") -> tuple[int, ...]:
    """Seeds as an integer, a list of integers, or text such as ``"0-29"`` or ``"0-9,20,30-39"``."""
    if isinstance(value, str):
        if len(value) > MAX_SEED_TEXT:
            raise UarmError(f"{name} is {len(value):,} characters long; at most {MAX_SEED_TEXT:,} are read", where)
        ranges: list[tuple[int, int]] = []
        for part in value.split(","):
            part = part.strip()
            lo_text, dash, hi_text = part.partition("-")
            try:
                lo = int(lo_text, 10)
                hi = int(hi_text, 10) if dash else lo
            except ValueError:
                raise UarmError(f"{name} must be a list of integers or ranges such as \"0-29\", got {show_value(value)}", where) from None
            for bound in (lo, hi):
                check_number(name, bound, SEED_RANGE, True, where)
            if hi < lo:
                raise UarmError(f"{name}: range {part} runs backwards", where)
            ranges.append((lo, hi))
        count = sum(hi - lo + 1 for lo, hi in ranges)  # counted before anything is expanded
        if count > MAX_RUNS:
            raise UarmError(f"{name} has {count:,} seeds; at most {MAX_RUNS:,} are supported", where)
        seeds = [s for lo, hi in ranges for s in range(lo, hi + 1)]
    elif isinstance(value, list):
        if len(value) > MAX_RUNS:
            raise UarmError(f"{name} lists more than {MAX_RUNS:,} seeds", where)
        seeds = [int(check_number(f"{name}[{i}]", v, SEED_RANGE, True, where)) for i, v in enumerate(value)]
    else:
        seeds = [int(check_number(name, value, SEED_RANGE, True, where))]
    if not seeds:
        raise UarmError(f"{name} is empty", where)
    _no_duplicates(name, seeds, where)
    return tuple(seeds)


def _no_duplicates(name: str, values: Sequence[Any], where: str | None) -> None:
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):  # seeds: fast, and bounded already
        if len(set(values)) == len(values):
            return
    seen: set[str] = set()
    for v in values:
        marker = json.dumps(v, sort_keys=True)
        if marker in seen:
            raise UarmError(f"{name} lists {show_value(v)} twice", where)
        seen.add(marker)


def parse_agents(value: Any, known: Sequence[str], where: str | None = None, name: str = "sweep.agents") -> tuple[str, ...]:
    """Agent names, as a list or one comma-separated string; each must be a known agent."""
    if isinstance(value, str):
        agents = [a.strip() for a in value.split(",")]
    elif isinstance(value, list) and all(isinstance(a, str) for a in value):
        agents = list(value)
    else:
        raise UarmError(f"{name} must be a list of agent names, got {show_value(value)}", where)
    if not agents or not all(agents):
        raise UarmError(f"{name} is empty", where)
    for a in agents:
        if a not in known:
            raise UarmError(f"{name}: unknown agent {show_value(a)} (known: {', '.join(known)})", where)
    _no_duplicates(name, agents, where)
    return tuple(agents)


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over``'s keys over ``base``'s, table by table (``bin = {height = 0.1}`` keeps the bin's other keys)."""
    merged = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _table(data: Mapping[str, Any], name: str, where: str | None) -> dict[str, Any]:
    table = data.get(name, {})
    if not isinstance(table, Mapping):
        raise UarmError(f"{name} must be a table ([{name}])", where)
    return dict(table)


def load_plan(path: str | Path, known_agents: Sequence[str] | None = None, learn: Mapping[str, Any] | None = None) -> Plan:
    """Read and expand a sweep file; every way it can be wrong is one line naming the key.
    ``learn``: settings over the file's ``[learn]`` for every run (an axis of the same key included)."""
    p = Path(path)
    data = read_toml(p)
    if learn:
        data = {**data, "learn": {**_table(data, "learn", str(p)), **learn}}
    return expand(data, str(p), base_dir=p.parent, known_agents=known_agents)


def expand(
    data: Mapping[str, Any],
    where: str | None = None,
    base_dir: Path = Path("."),
    known_agents: Sequence[str] | None = None,
) -> Plan:
    """The grid of a parsed sweep file: scenes x learning settings x agents x seeds,
    seeds innermost; every combination validated as a whole."""
    from uarm_tui.learn.agents import DEFAULT_LEARNER, learner_names
    from uarm_tui.learn.config import learn_from_mapping
    from uarm_tui.sim.factory import load_scene, scene_from_mapping

    known = tuple(known_agents or learner_names())
    unknown = sorted(set(data) - set(TABLES), key=str)
    if unknown:
        raise UarmError(f"unknown table [{show_key(unknown[0])}] (known tables: {', '.join(f'[{t}]' for t in TABLES)})", where)
    sweep = _table(data, "sweep", where)
    bad = sorted(set(sweep) - set(SWEEP_KEYS), key=str)
    if bad:
        raise UarmError(f"unknown key sweep.{show_key(bad[0])} (known keys: {', '.join(SWEEP_KEYS)})", where)
    agents = parse_agents(sweep.get("agents", [DEFAULT_LEARNER]), known, where)
    seeds = parse_seeds(sweep.get("seeds", [0]), where)
    budget = None
    if "episodes" in sweep:
        budget = int(check_number("sweep.episodes", sweep["episodes"], EPISODES_RANGE, True, where))

    check_size(data, sweep, len(agents), len(seeds), where)
    scenes = _scenes(data, sweep, where, base_dir, scene_from_mapping, load_scene)
    learn_axes, learns = _learn_grid(_table(data, "learn", where), where, learn_from_mapping)
    runs = []
    scene_data = [(name, scene.to_dict(), scene.digest()) for name, scene in scenes]  # once each, not per run
    learn_data = [learn.to_dict() for learn in learns]
    for (scene_name, scene_dict, digest), settings, agent, seed in itertools.product(scene_data, learn_data, agents, seeds):
        runs.append(Run(
            key=run_key(agent, seed, digest, settings, budget), agent=agent, seed=seed, scene_name=scene_name,
            scene=scene_dict, scene_digest=digest, learn=settings, budget=budget,
        ))
    check_unique(runs, where)
    axes: dict[str, tuple[Any, ...]] = {"scene": tuple(n for n, _ in scenes)}
    axes.update(learn_axes)
    axes["agent"] = agents
    axes["seed"] = seeds
    return Plan(tuple(runs), axes, where)


def check_size(data: Mapping[str, Any], sweep: Mapping[str, Any], agents: int, seeds: int, where: str | None) -> None:
    """Refuse a grid too large to check and expand in seconds, counted from the file's
    lengths before any scene or setting is checked or any run is built."""
    files = sweep.get("scenes", [])
    variants = data.get("scenes", {})
    n_scenes = (len(files) if isinstance(files, list) else 0) + (len(variants) if isinstance(variants, Mapping) else 0)
    if n_scenes > MAX_SCENES:
        raise UarmError(f"sweep.scenes and [scenes.*] make {n_scenes:,} scenes; at most {MAX_SCENES:,} are supported "
                        "(each is checked whole)", where)
    learn = data.get("learn", {})
    lists = [len(v) for v in learn.values() if isinstance(v, list)] if isinstance(learn, Mapping) else []
    n_settings = math.prod(lists)
    if n_settings > MAX_SETTINGS:
        raise UarmError(f"the [learn] lists make {n_settings:,} combinations of settings ({' x '.join(f'{n:,}' for n in lists)}); "
                        f"at most {MAX_SETTINGS:,} are supported (each is checked whole)", where)
    check_runs(max(n_scenes, 1), n_settings, agents, seeds, where)


def check_runs(scenes: int, settings: int, agents: int, seeds: int, where: str | None = None) -> None:
    """Refuse a grid of more than ``MAX_RUNS`` runs, from its axes' lengths."""
    total = scenes * settings * agents * seeds
    if total > MAX_RUNS:
        raise UarmError(
            f"the grid has {total:,} runs ({scenes:,} scenes x {settings:,} settings x {agents:,} agents x {seeds:,} seeds); "
            f"at most {MAX_RUNS:,} are supported", where,
        )


def _scenes(data, sweep, where, base_dir, scene_from_mapping, load_scene) -> list[tuple[str, Any]]:
    base = _table(data, "scene", where)
    variants = _table(data, "scenes", where)
    files = sweep.get("scenes", [])
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise UarmError(f"sweep.scenes must be a list of scene file names, got {show_value(files)}", where)
    scenes: list[tuple[str, Any]] = []
    for name in files:
        path = Path(name) if Path(name).is_absolute() else base_dir / name
        scenes.append((Path(name).stem, load_scene(path)))
    for name, over in variants.items():
        if not isinstance(over, Mapping):
            raise UarmError(f"scenes.{show_key(name)} must be a table ([scenes.{show_key(name)}])", where)
        try:
            scene = scene_from_mapping(deep_merge(base, over), where)
        except UarmError as exc:
            raise UarmError(f"[scenes.{show_key(name)}]: {exc.problem}", where) from None
        scenes.append((str(name), scene))
    if not scenes:
        scenes.append((DEFAULT_SCENE, scene_from_mapping(base, where)))
    names = [n for n, _ in scenes]
    _no_duplicates("scene names (file stems and [scenes.NAME])", names, where)
    digests: dict[str, str] = {}
    for name, scene in scenes:
        if scene.digest() in digests:
            raise UarmError(f"scenes {digests[scene.digest()]} and {name} are the same scene", where)
        digests[scene.digest()] = name
    return scenes


def _learn_grid(table: Mapping[str, Any], where, learn_from_mapping) -> tuple[dict[str, tuple[Any, ...]], list[Any]]:
    """The [learn] table's axes (keys with a list of values) and every combination, validated."""
    fixed = {k: v for k, v in table.items() if not isinstance(v, list)}
    axes: dict[str, tuple[Any, ...]] = {}
    for k, v in table.items():
        if isinstance(v, list):
            if not v:
                raise UarmError(f"learn.{show_key(k)} is an empty list", where)
            _no_duplicates(f"learn.{show_key(k)}", v, where)
            axes[str(k)] = tuple(v)
    learns = []
    for combo in itertools.product(*axes.values()):
        learns.append(learn_from_mapping({**fixed, **dict(zip(axes, combo))}, where))
    return axes, learns


def check_unique(runs: Iterable[Run], where: str | None = None) -> None:
    """Two runs with one key would be one run twice (e.g. epsilon 0.3 and 3e-1)."""
    seen: dict[str, Run] = {}
    for r in runs:
        if r.key in seen:
            a = seen[r.key]
            raise UarmError(
                f"two runs have the same settings ({a.scene_name}/{a.agent}/seed {a.seed} and "
                f"{r.scene_name}/{r.agent}/seed {r.seed}): an axis lists one value twice", where,
            )
        seen[r.key] = r


def with_outputs(runs: Iterable[Run], keep_dir: Path | None, keep_curves: bool = False) -> list[Run]:
    """The runs with where to save their tables (``DIR/AGENT-seedN-KEY.npz``) and whether to keep curves."""
    out = []
    for r in runs:
        save_to = None if keep_dir is None else str(keep_dir / f"{r.agent}-seed{r.seed}-{r.key}.npz")
        out.append(dataclasses.replace(r, save_to=save_to, keep_curves=keep_curves))
    return out


def preset(
    agents: Sequence[str], seeds: Sequence[int], scene: Any, learn: Any, budget: int | None = None,
    scene_name: str = DEFAULT_SCENE,
) -> Plan:
    """A grid made in code (``compare``): the agents x the seeds on one scene and one setting."""
    check_runs(1, 1, len(agents), len(seeds))
    digest, scene_dict, settings = scene.digest(), scene.to_dict(), learn.to_dict()
    runs = tuple(
        Run(key=run_key(a, s, digest, settings, budget), agent=a, seed=s, scene_name=scene_name,
            scene=scene_dict, scene_digest=digest, learn=settings, budget=budget)
        for a in agents for s in seeds
    )
    check_unique(runs)
    return Plan(runs, {"scene": (scene_name,), "agent": tuple(agents), "seed": tuple(seeds)})
