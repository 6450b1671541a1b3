"""What every tabular learner shares: the table the test policy reads, exploration and the update hook.

Anything else a learner keeps (a second estimate, a model) lives in memory only (docs/architecture.md, "Module notes")."""

from __future__ import annotations

import random
from collections.abc import Sequence
from typing import Any

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.exploration import CountBonus
from uarm_tui.learn.learner import LearnerBase, UpdateHook
from uarm_tui.learn.qtable import QTable

__all__ = ["TabularAgent", "UpdateHook"]


class TabularAgent(LearnerBase):
    """Epsilon-greedy on ``table`` with random ties, or the count-based bonus
    (``exploration_bonus``, :class:`~uarm_tui.learn.exploration.CountBonus`).

    A terminal step never bootstraps (nothing follows it). A truncated step
    does: the state after it was not an end of the task, only of our patience.
    """

    name = ""
    always_explores = False
    ties_are_greedy = False  # True: a random pick among tied best actions is not exploration

    @classmethod
    def initial_values(cls, env: Any, config: LearnConfig, seed: int = 0) -> QTable:
        """The values a new run starts from: an empty table at ``q_init`` (no seed needed)."""
        return QTable(int(env.observation_space.n), int(env.action_space.n), config.q_init)

    def __init__(self, table: QTable, config: LearnConfig) -> None:
        if not isinstance(table, QTable):
            raise TypeError(f"the {self.name} learner keeps a Q-table, not {type(table).__name__}")
        super().__init__()
        table.q_init = config.q_init  # rows not yet visited start at this run's (possibly new) initial value
        self.table = table
        self.config = config
        self.n_actions = table.n_actions
        # ``update_hook`` (LearnerBase) hears every update of ``table``, planning updates too (the debug log)
        weight = 0.0 if self.always_explores else config.bonus_for(self.default_bonus)
        self.explorer: CountBonus | None = CountBonus(self.n_actions, weight) if weight > 0 else None
        # Whether act() is a function of (Q-row, epsilon, generator) alone (``choose``), so
        # a replay that records those can re-derive every choice: not under the bonus,
        # whose choices also depend on what was tried (and, for planners, exploration values).
        self.choices_replayable = self.explorer is None

    @property
    def values(self) -> QTable:
        """What every reader outside the learner reads (the table, as LearnedValues)."""
        return self.table

    # --- the training loop's calls (begin_episode, flush, take_episode, acted: LearnerBase) ---
    def act(self, obs: int, epsilon: float, rng: random.Random) -> tuple[int, bool]:
        """``(action, explored)``; explored: not the action the test policy takes
        (``greedy``), so an episode without exploration is the test episode and the
        stopping rule means what it says. (Q-learning keeps the report's meaning.)"""
        self._rng = rng
        self.epsilon = epsilon
        if self.explorer is not None:
            action = self.explorer.choose(obs, self.exploration_scores(obs), rng)
            row = self.table.row(obs)  # the row exists once the state is acted in, as under epsilon-greedy
            return action, action != row.index(max(row))
        return self.choose(self.table.row(obs), epsilon, rng)

    def behaviour_epsilon(self, epsilon: float) -> float:
        """The share of random actions the behaviour policy really used in an episode
        scheduled at ``epsilon`` (what the episode CSV logs): 1 for the random
        baseline, 0 under the bonus (its choices are deterministic but for ties)."""
        if self.always_explores:
            return 1.0
        return 0.0 if self.explorer is not None else epsilon

    def choose(self, row: Sequence[float], epsilon: float, rng: random.Random) -> tuple[int, bool]:
        """Epsilon-greedy on the values ``row`` (random ties): what ``act`` does without
        the bonus, and what ``replay --verify`` re-derives from recorded Q-values."""
        if self.always_explores or rng.random() < epsilon:
            return rng.randrange(self.n_actions), True
        best = max(row)
        if row.count(best) == 1:
            return row.index(best), False
        ties = [i for i, v in enumerate(row) if v == best]
        action = ties[rng.randrange(len(ties))]
        return action, not self.ties_are_greedy and action != ties[0]

    def greedy(self, obs: int) -> int:
        """The test policy: the best action, ties to the lowest index (np.argmax)."""
        return self.table.greedy(obs)

    def learn(self, obs: int, action: int, reward: float, next_obs: int, terminated: bool) -> None:
        raise NotImplementedError

    # --- for subclasses ------------------------------------------------------------------
    def exploration_scores(self, obs: int) -> list[float]:
        """What the bonus explorer maximises: the values plus each pair's bonus."""
        assert self.explorer is not None
        return self.explorer.scores(obs, self.table.row(obs))

    def count(self, obs: int, action: int, reward: float, terminated: bool) -> None:
        """Note a real step for the bonus (no-op under epsilon-greedy)."""
        if self.explorer is not None:
            self.explorer.record(obs, action, reward, terminated)

    def step_towards(self, obs: int, action: int, target: float, reward: float, next_obs: int, terminated: bool) -> float:
        """``Q[s,a] += learn_rate * (target - Q[s,a])`` on ``table``; returns the change."""
        old, new = self.table.move_towards(obs, action, target, self.config.learn_rate)
        if self.update_hook is not None:
            self.update_hook(obs, action, old, new, reward, next_obs, terminated)
        return new - old

    def policy_value(self, obs: int) -> float:
        """The expected value of ``obs`` under the behaviour policy of this episode:
        epsilon-greedy (random ties), or the bonus explorer's choice (mean over its ties)."""
        row = self.table.row(obs)
        if self.explorer is not None:
            scores = self.exploration_scores(obs)
            top = max(scores)
            picks = [v for v, s in zip(row, scores) if s == top]
            return sum(picks) / len(picks)
        return self.epsilon * (sum(row) / len(row)) + (1.0 - self.epsilon) * max(row)
