"""Learners that plan with a model of their own: Dyna-Q and prioritized sweeping.

They learn the model from the ``(obs, action, reward, next_obs, terminated)``
tuples of their real steps (:class:`~uarm_tui.learn.model.LearnedModel`) and
never see the environment, let alone its exact ``transition``.

With the bonus switched on (``exploration_bonus`` > 0, their default) they
explore by *optimism for untried pairs*: a second table E of exploration values,
backed up over the same model, in which a pair never tried is worth
``q_init + UNTRIED_OPTIMISM`` and a tried pair its model target (its outcome is
known exactly, the task being deterministic). They act greedily on E, so the
optimism of untried pairs propagates back and steers whole episodes towards
them; among tied untried pairs the action whose first tries least often failed
goes first (:class:`~uarm_tui.learn.exploration.CountBonus`). That makes it a
tried/untried flag, not a count-based bonus: the weight only switches it on
(when it set the optimism, weights 0.1, 1 and 10 gave prioritized sweeping the
same median episodes to optimal over seeds 0-9), so it sets nothing else. ``table`` holds the plain estimates and stays the test policy.
The model and E live in memory only: not saved, rebuilt after a resume.

With ``planning_steps = 0`` both do only the real step's backup and nothing
else differs, so dyna-q and prioritized sweeping are then the same learner.
"""

from __future__ import annotations

import heapq

from uarm_tui.learn.agents.base import TabularAgent
from uarm_tui.learn.config import PLANNER_BONUS
from uarm_tui.learn.model import LearnedModel
from uarm_tui.learn.qtable import QTable

UNTRIED_OPTIMISM = 1.0  # how much an untried pair is worth above q_init in E (any weight > 0)


class PlanningAgent(TabularAgent):
    """Shared by the two planners: the model, the backup and the exploration values."""

    default_bonus = PLANNER_BONUS  # the count-based bonus is on unless [learn] exploration_bonus says otherwise

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.model = LearnedModel()
        self.plus: QTable | None = None  # E: exploration values, optimistic for untried pairs
        if self.explorer is not None:
            self.plus = QTable(self.table.n_states, self.n_actions, self.table.q_init + UNTRIED_OPTIMISM)

    def exploration_scores(self, obs: int) -> list[float]:
        return self.plus.row(obs) if self.plus is not None else super().exploration_scores(obs)

    def learn(self, obs: int, action: int, reward: float, next_obs: int, terminated: bool) -> None:
        self.count(obs, action, reward, terminated)
        self.model.record(obs, action, reward, next_obs, terminated)
        self.after_real_step(obs, action)

    def after_real_step(self, obs: int, action: int) -> None:
        raise NotImplementedError

    def targets(self, obs: int, action: int) -> tuple[float, float | None]:
        """The model's one-step targets for ``table`` and for E (None without the bonus)."""
        reward, next_obs, done = self.model.outcome(obs, action)
        g = self.config.discount
        target = reward if done else reward + g * self.table.best_value(next_obs)
        if self.plus is None:
            return target, None
        return target, reward if done else reward + g * self.plus.best_value(next_obs)

    def backup(self, obs: int, action: int) -> float:
        """Set the pair to its model targets in both tables; returns the larger change.

        Full backups, not ``learn_rate`` steps: the learned model holds one outcome
        per pair (the task is deterministic), so a step size below 1 would only
        slow planning down."""
        target, plus = self.targets(obs, action)
        reward, next_obs, done = self.model.outcome(obs, action)
        row = self.table.row(obs)
        old = row[action]
        row[action] = target
        if self.update_hook is not None:
            self.update_hook(obs, action, old, target, reward, next_obs, done)
        change = abs(target - old)
        if plus is not None:
            assert self.plus is not None
            prow = self.plus.row(obs)
            change = max(change, abs(plus - prow[action]))
            prow[action] = plus
        return change

    def residual(self, obs: int, action: int) -> float:
        """How far the pair is from its targets (the larger of the two tables)."""
        target, plus = self.targets(obs, action)
        r = abs(target - self.table.row(obs)[action])
        if plus is not None:
            assert self.plus is not None
            r = max(r, abs(plus - self.plus.row(obs)[action]))
        return r

    def state_values(self, obs: int) -> tuple[float, float]:
        return self.table.best_value(obs), (self.plus.best_value(obs) if self.plus is not None else 0.0)


class DynaQAgent(PlanningAgent):
    """Dyna-Q (Sutton, 1990). Each real step: record ``(r, s', done)`` for
    ``(s, a)`` in the model, then the update
    ``Q[s,a] = r + discount * max_a' Q[s',a']`` (``r`` alone if done), then
    ``planning_steps`` times the same update for a remembered pair drawn
    uniformly at random (the episode's generator) with its remembered outcome.
    Updates are full backups (``learn_rate`` is not used; see ``backup``)."""

    name = "dyna-q"

    def after_real_step(self, obs: int, action: int) -> None:
        self.backup(obs, action)
        pairs = self.model.pairs
        rng = self._rng
        for _ in range(self.config.planning_steps):
            s, a = pairs[rng.randrange(len(pairs))]
            self.backup(s, a)


class PrioritizedSweepingAgent(PlanningAgent):
    """Prioritized sweeping (Moore & Atkeson, 1993). Each real step: record it in
    the model and set ``Q[s,a] = r + discount * max_a' Q[s',a']`` (``r`` alone if
    done); if that changed the value of ``s``, queue every remembered pair leading
    to ``s`` with priority ``|target - Q|`` (only above ``priority_threshold``).
    Then up to ``planning_steps`` times: pop the pair with the highest priority,
    update it the same way and queue its predecessors likewise. Values flow
    backwards from where they changed instead of at random. Full backups, as in
    Dyna-Q (``learn_rate`` is not used)."""

    name = "prioritized-sweeping"

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.queue: list[tuple[float, int, int, int]] = []
        self._pushed = 0

    def after_real_step(self, obs: int, action: int) -> None:
        self._update_and_spread(obs, action)
        threshold = self.config.priority_threshold
        queue = self.queue
        done = 0
        while queue and done < self.config.planning_steps:
            _, _, s, a = heapq.heappop(queue)
            if self.residual(s, a) > threshold:  # else stale: an earlier pop already did it
                self._update_and_spread(s, a)
                done += 1

    def _update_and_spread(self, obs: int, action: int) -> None:
        before = self.state_values(obs)
        self.backup(obs, action)
        if self.state_values(obs) != before:
            for s, a in self.model.leading_to(obs):
                self._queue(s, a)

    def _queue(self, obs: int, action: int) -> None:
        p = self.residual(obs, action)
        if p > self.config.priority_threshold:
            self._pushed += 1
            heapq.heappush(self.queue, (-p, self._pushed, obs, action))
