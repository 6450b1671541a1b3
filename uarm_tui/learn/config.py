"""Learning settings, with the seed report's defaults (its ``config.py``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping

from uarm_tui.learn.network_config import NetworkConfig
from uarm_tui.settings import Choice, Range, build, config_table, register_table, setting, to_mapping, validate_ranges

UNIT = Range(0.0, 1.0)
PLANNER_BONUS = 1.0  # the planners' exploration bonus when none is set (their class's ``default_bonus``)
MAX_ACTORS = 64  # actor processes of one run (docs/training.md: where the learner becomes the bottleneck)
ROUNDS, ASYNC, HOGWILD = "rounds", "async", "hogwild"
SHARED, APEX, A3C = "shared", "ape-x", "a3c"
# Mnih et al. 2016 (A3C, section 5.1): each actor-learner's final epsilon is one of
# these (with these probabilities), drawn once per actor-learner
A3C_FLOORS = ((0.1, 0.4), (0.01, 0.3), (0.5, 0.3))
ACTOR_DEFAULTS = {"actors": 1, "publish_every": 8, "actor_mode": ROUNDS, "actor_epsilon": SHARED}


@dataclasses.dataclass(frozen=True)
class LearnConfig:
    """Tabular learners with linearly decaying epsilon-greedy exploration, or a
    count-based bonus instead (``exploration_bonus``; see docs/learners.md).

    ``epsilon`` for episode k (1-based) is ``max(0, epsilon - (k - 1) * decay)``,
    the report's schedule; ``epsilon_decay`` defaults to ``epsilon * 1e-4``.
    """

    epsilon: float = setting(0.3, "initial share of exploratory actions", UNIT)
    epsilon_decay: float | None = setting(None, "epsilon lost per episode (default epsilon * 1e-4)", UNIT)
    discount: float = setting(0.8, "weight of the next state's best value", UNIT)
    learn_rate: float = setting(0.5, "step size of each update", Range(0.0, 1.0, lo_open=True))
    q_init: float = setting(0.0, "initial value of every state-action pair", Range(-1e6, 1e6))
    max_episodes: int = setting(10_000, "most episodes in total", Range(1, 100_000_000))
    min_episodes: int = setting(2_500, "episodes before the stopping rule may fire", Range(0, 100_000_000))
    planning_steps: int = setting(10, "model updates per real step (dyna-q, prioritized-sweeping)", Range(0, 100_000))
    exploration_bonus: float | None = setting(
        None,
        "weight of the count-based exploration bonus that replaces epsilon-greedy; 0 turns it off "
        f"(default 0, {PLANNER_BONUS:g} for the planners, for which any weight above 0 only switches on "
        "their optimism for untried pairs)",
        Range(0.0, 1e6),
    )
    priority_threshold: float = setting(1e-6, "smallest change prioritized sweeping queues", Range(0.0, 1e6))
    exploring_starts: float = setting(
        0.0, "share of training episodes that start with the gripper above a random point (tests never do)", UNIT
    )
    exploring_heights: bool = setting(
        False, "exploring starts at every height above the object, not only the start height (continuous scenes, "
        "whose env offers them; elsewhere no effect)"
    )
    actors: int = setting(
        1, "actor processes playing episodes for this one learner (1: the learner plays its own, the serial run)",
        Range(1, MAX_ACTORS),
    )
    publish_every: int = setting(
        8, "episodes each actor plays on one copy of the values before the learner sends it fresh ones", Range(1, 10_000)
    )
    actor_mode: str = setting(
        ROUNDS, "rounds: byte-identical runs for a seed; async: actors never wait for each other (not reproducible); "
        "hogwild: actor-learners that each learn into one shared table, no central learner (fastest, not reproducible)",
        Choice((ROUNDS, ASYNC, HOGWILD)),
    )
    actor_epsilon: str = setting(
        SHARED, "shared: every actor explores at the schedule's epsilon; ape-x: actor i of N at epsilon^(1 + 7i/(N-1)); "
        "a3c: actor i's schedule ends at its own floor, epsilon times 0.1, 0.01 or 0.5 (drawn once, as Mnih et al. 2016)",
        Choice((SHARED, APEX, A3C)),
    )
    network: NetworkConfig = NetworkConfig()  # [learn.network]: linear-q and dqn only

    def __post_init__(self) -> None:
        validate_ranges(self)

    @property
    def decay(self) -> float:
        return self.epsilon * 1e-4 if self.epsilon_decay is None else self.epsilon_decay

    def bonus_for(self, default: float) -> float:
        """The exploration bonus a learner uses: the setting, or ``default``, its class's ``default_bonus``."""
        return default if self.exploration_bonus is None else self.exploration_bonus

    def epsilon_for(self, episode: int) -> float:
        """Exploration rate of episode ``episode`` (1-based)."""
        return max(0.0, self.epsilon - (episode - 1) * self.decay)

    def to_dict(self) -> dict[str, Any]:
        """Plain data; ``exploring_starts`` and ``network`` only when used (so the manifests and
        sweep keys made before it existed stay what they were)."""
        out = to_mapping(self)
        if self.exploring_starts == 0.0:
            del out["exploring_starts"]
        if not self.exploring_heights:
            del out["exploring_heights"]
        if self.network == NetworkConfig():
            del out["network"]
        else:
            out["network"] = self.network.to_dict()
        for name, default in ACTOR_DEFAULTS.items():
            if out[name] == default:
                del out[name]
        return out

    def actor_epsilon_for(self, episode: int, actor: int) -> float:
        """The exploration rate of episode ``episode`` played by actor ``actor`` (of
        ``actors``): the schedule's, or under ``ape-x`` Horgan et al.'s spread of it."""
        eps = self.epsilon_for(episode)
        if self.actors < 2 or self.actor_epsilon == SHARED:
            return eps
        if self.actor_epsilon == A3C:
            return max(eps, self.epsilon * a3c_floor(actor))
        return eps ** (1.0 + 7.0 * actor / (self.actors - 1))


def a3c_floor(actor: int) -> float:
    """Actor-learner ``actor``'s share of the initial epsilon that its schedule ends at:
    drawn from :data:`A3C_FLOORS` by a generator of the actor's own (the same for every
    run, so the set of floors of N actor-learners is known in advance)."""
    import random

    draw = random.Random(f"uarm-tui:a3c-floor:{actor}").random()
    for floor, p in A3C_FLOORS:
        if draw < p:
            return floor
        draw -= p
    return A3C_FLOORS[-1][0]


def learn_from_mapping(data: Mapping[str, Any], where: str | None = None) -> LearnConfig:
    return build(LearnConfig, data, where, prefix="learn.")


def load_learn(path: str | Path | None) -> LearnConfig:
    """The ``[learn]`` table of a TOML config file, or the defaults."""
    if path is None:
        return LearnConfig()
    return learn_from_mapping(config_table(path, "learn"), str(path))


register_table("learn", LearnConfig)
