"""On-policy TD control: SARSA and Expected SARSA."""

from __future__ import annotations

import random

from uarm_tui.learn.agents.base import TabularAgent


class SarsaAgent(TabularAgent):
    """``Q[s,a] += learn_rate * (r + discount * Q[s',a'] - Q[s,a])`` where ``a'`` is
    the action actually taken in ``s'`` (so exploratory moves count against the
    values, unlike Q-learning).

    ``a'`` is not known when ``learn`` is called, so the update waits for the
    next ``act``. A terminal step is applied at once (target ``r``). A truncated
    step never gets an ``a'``; it still bootstraps, as everywhere in this project,
    from the expected value of ``s'`` under the episode's policy (the Expected
    SARSA target), applied by ``begin_episode`` or ``flush``.
    """

    name = "sarsa"
    table_is_everything = True  # parallel actors may learn on their copies as they play
    settles_when_acted = True  # the update waiting for a' is made in acted()

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.pending: tuple[int, int, float, int] | None = None

    def act(self, obs: int, epsilon: float, rng: random.Random) -> tuple[int, bool]:
        action, explored = super().act(obs, epsilon, rng)
        self.acted(obs, action)
        return action, explored

    def acted(self, obs: int, action: int) -> None:
        """The deferred update of the step before, now that ``a'`` is known."""
        p = self.pending
        if p is not None:
            self.pending = None
            s, a, r, s2 = p
            if s2 == obs:
                self.step_towards(s, a, r + self.config.discount * self.table.row(obs)[action], r, s2, False)
            else:  # the episode ended by truncation and nobody called begin_episode
                self._bootstrap(s, a, r, s2)

    def learn(self, obs: int, action: int, reward: float, next_obs: int, terminated: bool) -> None:
        self.flush()  # a step that no act() followed (greedy play with learning)
        self.count(obs, action, reward, terminated)
        if terminated:
            self.step_towards(obs, action, reward, reward, next_obs, True)
        else:
            self.pending = (obs, action, reward, next_obs)

    def flush(self) -> None:
        if self.pending is not None:
            s, a, r, s2 = self.pending
            self.pending = None
            self._bootstrap(s, a, r, s2)

    def _bootstrap(self, s: int, a: int, r: float, s2: int) -> None:
        self.step_towards(s, a, r + self.config.discount * self.policy_value(s2), r, s2, False)


class ExpectedSarsaAgent(TabularAgent):
    """``Q[s,a] += learn_rate * (r + discount * sum_a' pi(a'|s') Q[s',a'] - Q[s,a])``,
    ``pi`` the behaviour policy of the episode: epsilon-greedy with this
    episode's epsilon (``epsilon * mean Q[s'] + (1 - epsilon) * max Q[s']``), or
    under the bonus the mean value of the pairs it would choose from. Updates at
    once: nothing is deferred, so truncation needs no special case."""

    name = "expected-sarsa"
    table_is_everything = True  # parallel actors may learn on their copies as they play

    def learn(self, obs: int, action: int, reward: float, next_obs: int, terminated: bool) -> None:
        self.count(obs, action, reward, terminated)
        target = reward if terminated else reward + self.config.discount * self.policy_value(next_obs)
        self.step_towards(obs, action, target, reward, next_obs, terminated)
