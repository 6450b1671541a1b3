"""A toy learner: "a new learner is one file plus one registry line" (issue 30).

Every-visit Monte-Carlo control on a Q-table: epsilon-greedy (ties to the lowest
action), and when an episode ends each pair it took moves towards the return that
followed it, ``Q[s,a] += learn_rate * (G - Q[s,a])`` with ``G = r + discount * G'``.
Written against ``learn.learner`` (the seam) and ``learn.qtable`` alone; ``ENTRY`` is
its one registry line (``register_learner(ENTRY)``, see tests/test_toy_learner.py).
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from typing import Any

from uarm_tui.learn.agents import LearnerEntry
from uarm_tui.learn.learner import LearnerBase
from uarm_tui.learn.qtable import QTable


class MonteCarloToy(LearnerBase):
    """Every-visit Monte-Carlo: ``Q[s,a] += learn_rate * (G - Q[s,a])`` at the episode's end."""

    name = "toy-mc"
    choices_replayable = True  # act() is choose() on the table's row

    @classmethod
    def initial_values(cls, env: Any, config: Any, seed: int = 0) -> QTable:
        return QTable(int(env.observation_space.n), int(env.action_space.n), config.q_init)

    def __init__(self, values: QTable, config: Any) -> None:
        super().__init__()
        self.table, self.config = values, config
        self._episode: list[tuple[int, int, float, int, bool]] = []

    @property
    def values(self) -> QTable:
        return self.table

    def behaviour_epsilon(self, epsilon: float) -> float:
        return epsilon

    def choose(self, row: Sequence[float], epsilon: float, rng: random.Random) -> tuple[int, bool]:
        if rng.random() < epsilon:
            return rng.randrange(len(row)), True
        return list(row).index(max(row)), False

    def act(self, obs: int, epsilon: float, rng: random.Random) -> tuple[int, bool]:
        return self.choose(self.table.row(obs), epsilon, rng)

    def greedy(self, obs: int) -> int:
        return self.table.greedy(obs)

    def learn(self, obs: int, action: int, reward: float, next_obs: int, terminated: bool) -> None:
        self._episode.append((obs, action, reward, next_obs, terminated))
        if terminated:
            self.flush()

    def flush(self) -> None:
        """The episode's updates, last step first (a truncated episode's return ends at its cut)."""
        g, steps, self._episode = 0.0, self._episode, []
        for obs, action, reward, next_obs, terminated in reversed(steps):
            g = reward + self.config.discount * g
            row = self.table.row(obs)
            old = row[action]
            row[action] = new = old + self.config.learn_rate * (g - old)
            if self.update_hook is not None:  # the actors' driver hears which rows changed
                self.update_hook(obs, action, old, new, reward, next_obs, terminated)


ENTRY = LearnerEntry(MonteCarloToy.name, MonteCarloToy)  # its one registry line (a Q-table: the default storage)
