"""Learning settings, with the seed report's defaults (its ``config.py``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping

from uarm_tui.settings import Range, build, config_table, register_table, setting, to_mapping, validate_ranges

UNIT = Range(0.0, 1.0)
AGENTS = ("qlearning", "random", "sarsa", "expected-sarsa", "double-q", "dyna-q", "prioritized-sweeping")
PLANNERS = ("dyna-q", "prioritized-sweeping")  # learners with a model, for which the bonus defaults on
PLANNER_BONUS = 1.0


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
        f"(default 0, {PLANNER_BONUS:g} for {' and '.join(PLANNERS)}, for which any weight above 0 only switches on "
        "their optimism for untried pairs)",
        Range(0.0, 1e6),
    )
    priority_threshold: float = setting(1e-6, "smallest change prioritized sweeping queues", Range(0.0, 1e6))
    exploring_starts: float = setting(
        0.0, "share of training episodes that start with the gripper above a random point (tests never do)", UNIT
    )

    def __post_init__(self) -> None:
        validate_ranges(self)

    @property
    def decay(self) -> float:
        return self.epsilon * 1e-4 if self.epsilon_decay is None else self.epsilon_decay

    def bonus_for(self, agent: str) -> float:
        """The exploration bonus ``agent`` uses: the setting, or its learner's default."""
        if self.exploration_bonus is not None:
            return self.exploration_bonus
        return PLANNER_BONUS if agent in PLANNERS else 0.0

    def epsilon_for(self, episode: int) -> float:
        """Exploration rate of episode ``episode`` (1-based)."""
        return max(0.0, self.epsilon - (episode - 1) * self.decay)

    def to_dict(self) -> dict[str, Any]:
        """Plain data; ``exploring_starts`` only when used (so the manifests and
        sweep keys made before it existed stay what they were)."""
        out = to_mapping(self)
        if self.exploring_starts == 0.0:
            del out["exploring_starts"]
        return out


def learn_from_mapping(data: Mapping[str, Any], where: str | None = None) -> LearnConfig:
    return build(LearnConfig, data, where, prefix="learn.")


def load_learn(path: str | Path | None) -> LearnConfig:
    """The ``[learn]`` table of a TOML config file, or the defaults."""
    if path is None:
        return LearnConfig()
    return learn_from_mapping(config_table(path, "learn"), str(path))


register_table("learn", LearnConfig)
