"""``replay --verify``: re-run a replay and report the first thing that differs.

Two independent checks, step by step:

* the simulator: a fresh :class:`~uarm_tui.sim.factory.PickPlaceEnv` built from the
  recorded scene is reset and given the recorded actions; every reward, rule,
  observation, label, grip state, object status and position (gripper, object,
  bin, the move's path; within ``POSITION_TOLERANCE``) and the episode's end
  must match;
* the agent: from the recorded generator seed (``rng``) and epsilon, and the recorded
  Q-values of each state (read back as :class:`RecordedValues`, a
  :class:`~uarm_tui.learn.values.LearnedValues`), the agent class named in the
  header must choose the recorded action and exploration flag (``agent.choose``;
  the greedy action of those values for test episodes).

So every saved replay doubles as a determinism check of simulator and learner.
The Q-values themselves come from the table and are not re-derived.
"""

from __future__ import annotations

import dataclasses
import math
import random
from typing import Any

import numpy as np

from uarm_tui.learn.agents import make_agent
from uarm_tui.learn.episode import step_record
from uarm_tui.learn.values import choice_values
from uarm_tui.replay.format import Replay
from uarm_tui.replay.schema import DRAWN, HUMAN
from uarm_tui.numbers import plural, signed, words
from uarm_tui.sim.factory import PickPlaceEnv

POSITION_TOLERANCE = 1e-9  # metres (a nanometre): exact in practice, robust to last-bit float noise


@dataclasses.dataclass(frozen=True)
class Difference:
    step: int
    field: str
    recorded: Any
    actual: Any
    source: str = "a fresh simulator"

    def describe(self) -> str:
        return f"step {self.step}: {self.field} differs: the replay says {_show(self.recorded)}, {self.source} gives {_show(self.actual)}"


@dataclasses.dataclass(frozen=True)
class Verification:
    replay: Replay
    difference: Difference | None
    steps_checked: int
    largest_deviation: float  # metres, over every compared position
    choices_checked: bool = True  # False: the actions were taken as recorded (not re-derived)

    @property
    def ok(self) -> bool:
        return self.difference is None

    def summary(self) -> str:
        if self.difference is not None:
            return f"{self.replay.path}: MISMATCH at {self.difference.describe()}"
        o = self.replay.outcome
        h = self.replay.header
        policy = "greedy" if h["greedy"] else f"generator {h['rng']!r}, epsilon {h['epsilon']:.4g}"
        if h["agent"] == HUMAN:
            chooser = "(a person chose the actions)"
        elif not self.choices_checked:
            chooser = (
                f"(the actions as recorded: the {h['agent']} agent's exploration depends on what it had tried, "
                "which a replay does not record)"
            )
        else:
            chooser = f"and the {h['agent']} agent's choices ({policy})"
        result = "success" if o["success"] else f"no success ({words(o['rule_name'])})"
        return (
            f"{self.replay.path}: OK: all {self.steps_checked} steps match a fresh simulator "
            f"(rewards, rules, observations, positions within {POSITION_TOLERANCE:g} m, largest difference "
            f"{self.largest_deviation:.3g} m) {chooser}; "
            f"return {signed(o['return'])}, {result} in {plural(o['actions'], 'action')}"
        )


def _show(v: Any) -> str:
    """A value for people: floats to 6 significant digits (``-0.28``, not
    ``-0.27999999999999997``), long paths as their length."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, tuple):
        if len(v) > 4:
            return f"{len(v)} points"
        return "(" + ", ".join(_show(x) for x in v) + ")"
    return repr(v)


EXACT_FIELDS = ("reward", "rule", "rule_name", "next_obs", "label", "engaged", "holding", "object_status")
POSITION_FIELDS = ("gripper", "object", "bin", "path")


def _deviation(a: Any, b: Any) -> float:
    """Largest coordinate difference between two points (or point lists); inf if shapes differ."""
    if a is None or b is None:
        return 0.0 if a is None and b is None else math.inf
    if len(a) != len(b):
        return math.inf
    if a and isinstance(a[0], tuple):
        return max((_deviation(p, q) for p, q in zip(a, b)), default=0.0)
    return max((abs(float(x) - float(y)) for x, y in zip(a, b)), default=0.0)


class RecordedValues:
    """The Q-values a replay recorded, one row per observation seen (LearnedValues;
    read-only, never saved)."""

    kind = "recorded"

    def __init__(self, n_actions: int, skips: bool = False) -> None:
        self.n_actions = n_actions
        self.rows: dict[Any, tuple[float, ...]] = {}
        self.masks: dict[Any, np.ndarray] = {}  # skips: each code's blocked moves, as the learner read them
        self.blocked = self._recorded_mask if skips else None

    def __len__(self) -> int:
        return len(self.rows)

    def record(self, obs: Any, q_values: tuple[float, ...], blocked: np.ndarray | None = None) -> None:
        self.rows[obs] = q_values
        if blocked is not None:
            self.masks[obs] = blocked

    def action_values(self, obs: Any) -> np.ndarray:
        return np.array(self.rows[obs], dtype=np.float64)

    def _recorded_mask(self, obs: Any) -> np.ndarray:
        return self.masks[obs]

    def greedy_action(self, obs: Any) -> int:
        """The highest recorded value (ties to the lowest action), among the moves the
        learner does not skip (``skips``: the masks recorded beside the values)."""
        return int(np.argmax(choice_values(self, obs)))

    def has_values(self, obs: Any) -> bool:
        return obs in self.rows

    def copy(self) -> "RecordedValues":
        other = RecordedValues(self.n_actions, self.blocked is not None)
        other.rows, other.masks = dict(self.rows), dict(self.masks)
        return other

    def to_arrays(self) -> dict[str, np.ndarray]:
        raise TypeError("recorded Q-values are not saved")

    def manifest_fields(self) -> dict[str, Any]:
        raise TypeError("recorded Q-values are not saved")


def verify_replay(replay: Replay) -> Verification:
    h = replay.header
    env = PickPlaceEnv(replay.scene)
    at = h.get("layout_at")
    options = {k: v for k, v in (("layout", h.get("layout")), ("gripper", h.get("start"))) if v is not None}
    if options.get("layout") == DRAWN:  # a uniform scene's drawn layout: played where it was, as reset(options) plays one
        del options["layout"]
        options.update((name, tuple(at[name])) for name in ("object", "bin") if getattr(replay.scene.layout, name) == "uniform")
    obs, start_info = env.reset(options=options or None)  # the recorded start layout (and exploring start)
    if at is not None:
        actual = start_info["layout"]
        for name in ("object", "bin"):
            if _deviation(tuple(at[name]), tuple(actual[name])) > POSITION_TOLERANCE:
                diff = Difference(0, f"start layout's {name}", tuple(at[name]), tuple(actual[name]))
                return Verification(replay, diff, 0, 0.0)
    human = h["agent"] == HUMAN  # a person chose every action: only the simulator is checked
    agent = None if human else make_agent(h["agent"], None, replay.learn, env)
    skip = None if agent is None else agent.values.blocked  # a function learner's skip_blocked (env.blocked_actions)
    seen = RecordedValues(int(env.action_space.n), skip is not None)  # the recorded Q-values so far
    rng = random.Random(h["rng"])  # None for greedy episodes, which draw nothing
    largest = 0.0
    n = len(replay.steps)

    as_recorded = agent is None or (not h["greedy"] and not agent.choices_replayable)

    def done(diff: Difference | None, checked: int) -> Verification:
        return Verification(replay, diff, checked, largest, choices_checked=not as_recorded)

    for rec in replay.steps:
        k = rec.index
        index = env.obs_index(obs)  # what a record keeps (a feature vector's state code)
        if rec.obs != index:
            return done(Difference(k, "obs", rec.obs, index), k - 1)
        seen.record(index, rec.q_values, None if skip is None else skip(obs))
        if as_recorded:
            # a person's choices, or a learner whose exploration depends on counts a replay
            # does not record: the actions are taken as recorded, the simulator still checked
            action, explored = rec.action, rec.explored
        elif h["greedy"]:
            action, explored = seen.greedy_action(index), False
        else:
            action, explored = agent.choose(seen.action_values(index).tolist(), h["epsilon"], rng)
        source = f"the {h['agent']} agent (recorded generator, epsilon and Q-values)"
        if action != rec.action:
            return done(Difference(k, "action", f"{rec.action} ({rec.label})", f"{action} ({env.action_label(action)})", source), k - 1)
        if explored != rec.explored:
            return done(Difference(k, "explored", rec.explored, explored, source), k - 1)
        next_obs, reward, terminated, truncated, info = env.step(rec.action)
        fresh = step_record(env, k, rec.action, explored, reward, info, obs, next_obs, rec.q_values)
        for name in EXACT_FIELDS:
            recorded, actual = getattr(rec, name), getattr(fresh, name)
            if recorded != actual:
                return done(Difference(k, name, recorded, actual), k - 1)
        for name in POSITION_FIELDS:
            recorded, actual = getattr(rec, name), getattr(fresh, name)
            dev = _deviation(recorded, actual)
            if not dev <= POSITION_TOLERANCE:
                return done(Difference(k, name, recorded, actual), k - 1)
            largest = max(largest, dev)
        ended = terminated or truncated
        if ended and k < n:
            return done(Difference(k, "episode end", "more steps follow", "the episode ends here"), k - 1)
        if not ended and k == n:
            return done(Difference(k, "episode end", "the episode ends here", "the episode goes on"), k - 1)
        obs = next_obs
    if bool(info["is_success"]) != bool(replay.outcome["success"]):
        return done(Difference(n, "success", replay.outcome["success"], bool(info["is_success"])), n)
    return done(None, n)
