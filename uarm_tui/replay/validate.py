"""Checking a replay's header and steps against the format and the recorded scene.

Every check raises ``FILE: line N: problem``; the outcome checks make sure the
header says what the steps add up to, so an edited file cannot pass unnoticed.
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import json
from pathlib import Path
from typing import Any

from uarm_tui import __version__
from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import LEARNERS
from uarm_tui.learn.config import MAX_ACTORS, LearnConfig, learn_from_mapping
from uarm_tui.learn.episode import StepRecord
from uarm_tui.replay.checks import MAX_COORD, Fields, line_error
from uarm_tui.replay.schema import (
    DRAWN,
    HEADER_KEYS,
    MAX_EPISODE,
    MAX_REWARD,
    MAX_SEED,
    OBJECT_STATUSES,
    OUTCOME_KEYS,
    STEP_KEYS,
    HUMAN,
    TAGS,
    VERSION,
)
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import Lattice, StateCodec, scene_from_mapping, space_sizes, state_codec, valid_layout
from uarm_tui.sim.interface import MAX_PATH_POINTS, RULE_BY_NUMBER, Place


@dataclasses.dataclass(frozen=True)
class Context:
    """What the step checks need from a validated header."""

    header: dict[str, Any]
    scene: SceneConfig
    learn: LearnConfig
    lattice: Lattice
    codec: StateCodec


@functools.lru_cache(maxsize=32)
def _scene(text: str) -> SceneConfig:
    """Strict scene building is slow (type hints); replays of one run share a scene."""
    return scene_from_mapping(json.loads(text))


@functools.lru_cache(maxsize=32)
def _learn(text: str) -> LearnConfig:
    return learn_from_mapping(json.loads(text))


@functools.lru_cache(maxsize=32)
def _drawn_layout_problem(scene: SceneConfig, obj: tuple[float, float], bin_xy: tuple[float, float]) -> str | None:
    """Why a drawn layout cannot start an episode of ``scene`` (``None``: it can); a
    fixed part must stand where the scene puts it."""
    for name, (x, y), spec in (("object", obj, scene.object), ("bin", bin_xy, scene.bin)):
        if getattr(scene.layout, name) != "uniform" and (abs(x - spec.x) > 1e-9 or abs(y - spec.y) > 1e-9):
            return f"the {name} is fixed at ({spec.x:g}, {spec.y:g}) in this scene, not at ({x:g}, {y:g})"
    return valid_layout(scene, obj, bin_xy)


def _lattice(scene: SceneConfig) -> tuple[Lattice, StateCodec]:
    codec = state_codec(scene)
    return codec.lattice, codec


@functools.lru_cache(maxsize=32)
def _n_observations(scene: SceneConfig) -> int:
    return space_sizes(scene)[0]


def check_header(obj: dict[str, Any], path: Path) -> Context:
    f = Fields(obj, path, 1, "the header")
    version = f.raw("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        f.fail(f"unknown replay format version {version!r}")
    if version > VERSION:
        f.fail(f"replay format version {version} is newer than this uarm-tui ({__version__}) reads (version {VERSION}); upgrade uarm-tui")
    f.only(HEADER_KEYS)
    f.text("package_version")
    created = f.text("created")
    try:
        datetime.datetime.fromisoformat(str(created))
    except ValueError:
        f.fail(f"created must be an ISO 8601 date and time, got {created!r}")
    f.text("tag", TAGS)
    agent = f.text("agent", [*sorted(LEARNERS), HUMAN])
    f.integer("seed", -MAX_SEED, MAX_SEED - 1)
    f.integer("episode", 0, MAX_EPISODE)
    greedy = f.boolean("greedy")
    epsilon = f.number("epsilon", 0.0, 1.0)
    if greedy and epsilon != 0.0:
        f.fail(f"a greedy episode has epsilon 0, got {epsilon!r}")
    rng = f.text("rng", nullable=True)
    if (greedy or agent == HUMAN) != (rng is None):
        f.fail("rng must be null for a greedy or human episode and the generator's seed string otherwise")
    if agent == HUMAN and (greedy or epsilon != 0.0):
        f.fail("a human episode is not greedy and has epsilon 0")
    checksum = f.text("table_checksum", nullable=True)
    if checksum is not None and (len(checksum) != 64 or any(c not in "0123456789abcdef" for c in checksum)):
        f.fail(f"table_checksum must be 64 lowercase hex digits or null, got {checksum[:70]!r}")
    try:
        scene = _scene(json.dumps(f.mapping("scene"), sort_keys=True))
        learn = _learn(json.dumps(f.mapping("learn"), sort_keys=True))
    except UarmError as exc:
        f.fail(exc.problem)
    digest = f.text("scene_digest")
    if digest != scene.digest():
        f.fail(f"scene_digest {digest!r} does not match the recorded scene ({scene.digest()!r}); edited by hand?")
    o = f.sub("outcome", "success, return, actions, ...")
    o.only(OUTCOME_KEYS)
    o.boolean("success")
    o.number("return", -MAX_REWARD * scene.max_actions, MAX_REWARD * scene.max_actions)
    actions = o.integer("actions", 1, scene.max_actions)
    o.integer("explorations", 0, actions)
    o.boolean("truncated")
    rule = o.integer("rule", 1, len(RULE_BY_NUMBER))
    o.text("rule_name", [RULE_BY_NUMBER[rule].name])
    layout = None
    if "layout" in obj:
        # a uniform scene's training episode plays a layout drawn for it alone: index -1, placed by layout_at
        layout = f.integer("layout", DRAWN if scene.layout.uniform else 0, scene.layout.checks - 1 if scene.layout.uniform else MAX_EPISODE)
        if layout == DRAWN and "layout_at" not in obj:
            f.fail(f"layout {DRAWN} (a layout drawn for the episode) needs layout_at, where it put the object and the bin")
    if "layout_at" in obj:
        if "layout" not in obj:
            f.fail("layout_at needs the layout it places")
        at = f.sub("layout_at", "object, bin")
        at.only(("object", "bin"))
        (x0, x1), (y0, y1), _ = scene.ranges()
        placed = []
        for key in ("object", "bin"):
            x, y = at.numbers(key, 2, MAX_COORD)
            if not (x0 - 1e-6 <= x <= x1 + 1e-6 and y0 - 1e-6 <= y <= y1 + 1e-6):
                at.fail(f"layout_at.{key} = [{x!r}, {y!r}] is outside the active space")
            placed.append((x, y))
        if layout == DRAWN:  # the closed-form check every drawn layout passed (sim/uniform.py): no physics
            why = _drawn_layout_problem(scene, placed[0], placed[1])
            if why is not None:
                at.fail(f"layout_at cannot be a start layout: {why}")
    if "actor" in obj:
        f.integer("actor", 0, MAX_ACTORS - 1)
    lattice, codec = _lattice(scene)
    if "start" in obj:
        start = obj["start"]
        if not (isinstance(start, list) and len(start) == 3 and all(type(i) is int for i in start)) or not all(
            0 <= i < n for i, n in zip(start, lattice.shape)
        ):
            f.fail(f"start must be a lattice point [ix, iy, iz] within {list(lattice.shape)}, got {start!r}")
    return Context(obj, scene, learn, lattice, codec)


def check_step(obj: Any, n: int, path: Path, ctx: Context, prev: StepRecord | None) -> StepRecord:
    f = Fields(obj, path, n, "a step")
    f.only(STEP_KEYS)
    lat, codec, scene = ctx.lattice, ctx.codec, ctx.scene
    index = f.integer("index")
    want = 1 if prev is None else prev.index + 1
    if index != want:
        f.fail(f"step index {index} out of order (expected {want})")
    if prev is not None and RULE_BY_NUMBER[prev.rule].ends:
        f.fail(f"step {index} follows step {prev.index}, which ended the episode (rule {prev.rule} {prev.rule_name})")
    action = f.integer("action", 0, lat.n_actions - 1)
    label = f.text("label")
    if label != lat.label(action):
        f.fail(f"label {label!r} does not match action {action} ({lat.label(action)!r})")
    explored = f.boolean("explored")
    if explored and ctx.header["greedy"]:
        f.fail("a greedy episode has no exploratory actions")
    reward = f.number("reward", -MAX_REWARD, MAX_REWARD)
    rule = f.integer("rule", 1, len(RULE_BY_NUMBER))
    f.text("rule_name", [RULE_BY_NUMBER[rule].name])
    n_obs = _n_observations(scene)
    obs = f.integer("obs", 0, n_obs - 1)
    if prev is not None and obs != prev.next_obs:
        f.fail(f"obs {obs} does not continue from step {prev.index}'s next_obs {prev.next_obs}")
    next_obs = f.integer("next_obs", 0, n_obs - 1)
    q_values = f.numbers("q_values", lat.n_actions)
    gripper = f.point("gripper")
    assert gripper is not None
    for axis, (v, (lo, hi)) in enumerate(zip(gripper, scene.ranges())):
        if not lo - 1e-6 <= v <= hi + 1e-6:
            f.fail(f"gripper[{axis}] = {v!r} is outside the active space [{lo:g}, {hi:g}]")
    level = f.integer("gripper_level", 0, lat.shape[2] - 1)
    if level != lat.index_of(gripper[2], 2):
        f.fail(f"gripper_level {level} does not match the gripper's height {gripper[2]!r}")
    engaged = f.boolean("engaged")
    holding = f.boolean("holding")
    obj_pos = f.point("object", nullable=True)
    status = str(f.text("object_status", OBJECT_STATUSES))
    if holding != (status == Place.HELD):
        f.fail(f"holding is {str(holding).lower()} but object_status is {status!r}")
    if holding and not engaged:
        f.fail("holding the object with a disengaged gripper")
    bin_pose = f.point("bin")
    path_points = f.points("path", MAX_PATH_POINTS)
    return StepRecord(
        index=index,
        action=action,
        label=label,
        explored=explored,
        reward=reward,
        rule=rule,
        rule_name=RULE_BY_NUMBER[rule].name,
        obs=obs,
        next_obs=next_obs,
        q_values=q_values,
        gripper=gripper,
        engaged=engaged,
        holding=holding,
        object=obj_pos,
        object_status=status,
        bin=bin_pose,  # type: ignore[arg-type]
        path=path_points,
    )


def check_outcome(ctx: Context, steps: list[StepRecord], path: Path) -> None:
    """The header's outcome must be what the steps add up to."""
    o = ctx.header["outcome"]

    def fail(problem: str) -> None:
        raise line_error(path, 1, problem)

    total = 0.0
    for s in steps:
        total += s.reward
    ret = float(o["return"])
    if abs(total - ret) > 1e-9 * max(1.0, abs(ret)):
        fail(f"outcome.return is {ret!r} but the steps' rewards add up to {total!r}")
    explorations = sum(s.explored for s in steps)
    if o["explorations"] != explorations:
        fail(f"outcome.explorations is {o['explorations']} but {explorations} steps are exploratory")
    last = steps[-1]
    if o["rule"] != last.rule:
        fail(f"outcome.rule is {o['rule']} but the last step's rule is {last.rule}")
    rule = RULE_BY_NUMBER[last.rule]
    if o["success"] != rule.success:
        fail(f"outcome.success is {str(o['success']).lower()} but the last rule ({rule.name}) says {str(rule.success).lower()}")
    if o["truncated"] == rule.ends:
        fail(f"outcome.truncated is {str(o['truncated']).lower()} but the last rule ({rule.name}) {'ends' if rule.ends else 'does not end'} the episode")
    if o["truncated"] and len(steps) != ctx.scene.max_actions:
        fail(f"a truncated episode has scene.max_actions = {ctx.scene.max_actions} actions, not {len(steps)}")
