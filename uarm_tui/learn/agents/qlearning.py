"""Q-learning (the report's learner) and the random baseline."""

from __future__ import annotations

from uarm_tui.learn.agents.base import TabularAgent


class QLearningAgent(TabularAgent):
    """Off-policy TD control: ``Q[s,a] += learn_rate * (r + discount * max_a' Q[s',a'] - Q[s,a])``.

    Terminal steps use ``r`` alone as the target. Ties between equal best values
    are broken at random during training, so untried actions are explored in
    random order rather than by index; as in the report, such a pick does not
    count as exploration (``ties_are_greedy``), which keeps its runs and the
    shipped table exactly as they were.
    """

    name = "qlearning"
    table_is_everything = True  # parallel actors may learn on their copies as they play
    ties_are_greedy = True

    def learn(self, obs: int, action: int, reward: float, next_obs: int, terminated: bool) -> None:
        self.count(obs, action, reward, terminated)
        target = reward if terminated else reward + self.config.discount * self.table.best_value(next_obs)
        self.step_towards(obs, action, target, reward, next_obs, terminated)


class RandomAgent(QLearningAgent):
    """The report's benchmark: every action is uniformly random (epsilon and the
    bonus are ignored). It still updates the table by Q-learning (off-policy),
    but its behaviour never uses it."""

    name = "random"
    always_explores = True
