"""Directed exploration: a count-based bonus, the alternative to epsilon-greedy.

Epsilon-greedy explores by dice: in this task 42 % of the state-action pairs
end the episode (a move through the object topples it), so dithering rarely
gets past the first two actions of the solution. The bonus explores by
bookkeeping instead. Each action is scored ``Q(s,a) + weight / sqrt(1 + n(s,a))``
where ``n`` counts the real tries of the pair (UCB-style optimism; not Dyna-Q+'s
bonus, which grows with the time since the pair was last tried); the highest
score is taken. (The planners use none of this score: their optimism is a
tried/untried flag backed up over their model, see ``agents/planning.py``; only
the tie-break below and the counts are shared.) Among equally scored pairs that were never tried, the
action whose first tries elsewhere least often ended the episode in a failure
goes first (``(failures + 1) / (tries + 2)``, counted per action over all
states): the only thing an agent that sees bare observation numbers can
generalise, and it keeps exploring episodes alive longer. Remaining ties are
broken by the episode's generator.

Everything here is learned from the agent's own transitions; nothing reads the
environment.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence


class CountBonus:
    """Visit counts per pair and first-try failure counts per action."""

    def __init__(self, n_actions: int, weight: float) -> None:
        self.n_actions = n_actions
        self.weight = float(weight)
        self.counts: dict[int, list[int]] = {}
        self.first_tries = [0] * n_actions
        self.first_failures = [0] * n_actions
        self.shares = [0.5] * n_actions  # failure_share of each action, kept current

    def count(self, obs: int, action: int) -> int:
        row = self.counts.get(obs)
        return 0 if row is None else row[action]

    def bonus(self, n: int) -> float:
        """The bonus of a pair tried ``n`` times."""
        return self.weight / math.sqrt(1.0 + n)

    def record(self, obs: int, action: int, reward: float, terminated: bool) -> None:
        """Count one real step (call once per step, before or after the update)."""
        row = self.counts.get(obs)
        if row is None:
            row = self.counts[obs] = [0] * self.n_actions
        if row[action] == 0:
            self.first_tries[action] += 1
            self.first_failures[action] += terminated and reward < 0
            self.shares[action] = self.failure_share(action)
        row[action] += 1

    def failure_share(self, action: int) -> float:
        return (self.first_failures[action] + 1) / (self.first_tries[action] + 2)

    def scores(self, obs: int, values: Sequence[float]) -> list[float]:
        """``values`` plus each pair's bonus (for learners whose values hold no bonus)."""
        row = self.counts.get(obs)
        if row is None:
            b = self.bonus(0)
            return [v + b for v in values]
        return [v + self.bonus(n) for v, n in zip(values, row)]

    def choose(self, obs: int, scores: Sequence[float], rng: random.Random) -> int:
        """The best-scored action; ties: untried pairs by failure share, then at random."""
        best = max(scores)
        if scores.count(best) == 1:  # the usual case, without building a list
            return scores.index(best)
        ties = [i for i, v in enumerate(scores) if v == best]
        row = self.counts.get(obs)
        untried = [i for i in ties if row is None or row[i] == 0]
        if len(untried) > 1:
            all_shares = self.shares
            shares = [all_shares[i] for i in untried]
            low = min(shares)
            ties = [i for i, s in zip(untried, shares) if s == low]
        elif untried:
            return untried[0]
        return ties[0] if len(ties) == 1 else ties[rng.randrange(len(ties))]
