"""Q*, the true optimal action values, for measuring how far a learner is from them.

Value iteration over the environment's exact model (``env.transition``, the
solver's oracle) on every state reachable from ``env.start_obs``:
``Q*(s,a) = r + discount * max_a' Q*(s',a')`` (``r`` alone on a terminal step),
iterated from zero until nothing changes. Like the learners' targets it ignores
the action limit: a truncated step bootstraps in this project, so the limit is
not part of the task's values.

For measurement only: no learner may read this. Results are cached in memory
per (scene digest, discount, start state), since the reachable graph is what costs (the
default scene: 589 states, 36,518 pairs; physics for each pair the transition
cache has not seen yet).
"""

from __future__ import annotations

import dataclasses
from collections import deque
from typing import Any

import numpy as np

from uarm_tui.learn.values import LearnedValues
from uarm_tui.sim.interface import PlanningEnv

TIE = 1e-9  # values closer than this count as equal when asking "is it optimal?"
MAX_SWEEPS = 100_000

_CACHE: dict[tuple[str, float, int], "QStar"] = {}


@dataclasses.dataclass(frozen=True)
class GreedyPath:
    """One greedy episode through the exact model."""

    pairs: tuple[tuple[int, int], ...]
    rewards: tuple[float, ...]
    success: bool

    @property
    def actions(self) -> tuple[int, ...]:
        return tuple(a for _, a in self.pairs)

    @property
    def undiscounted_return(self) -> float:
        return float(sum(self.rewards))


@dataclasses.dataclass(frozen=True, eq=False)
class QStar:
    discount: float
    start: int
    index: dict[int, int]  # observation -> row of ``q``
    q: np.ndarray  # (reachable states, actions), float64
    sweeps: int

    @classmethod
    def compute(cls, env: PlanningEnv, discount: float, start: int | None = None) -> "QStar":
        """Q* of ``env``'s scene under ``discount`` on the states reachable from
        ``start`` (default ``env.start_obs``; with random layouts pass each
        layout's start). Cached per (scene digest, discount, start)."""
        first = int(env.start_obs if start is None else start)
        key = (env.scene.digest(), float(discount), first)
        hit = _CACHE.get(key)
        if hit is None:
            hit = _CACHE[key] = cls._iterate(env, float(discount), first)
        return hit

    @classmethod
    def _iterate(cls, env: PlanningEnv, discount: float, start: int) -> "QStar":
        n_actions = int(env.action_space.n)
        index = {start: 0}
        order = deque([start])
        rewards: list[list[float]] = []
        nexts: list[list[int]] = []  # -1: terminal
        while order:
            obs = order.popleft()
            r_row, n_row = [], []
            for a in range(n_actions):
                t = env.transition(obs, a)
                r_row.append(float(t.reward))
                if t.terminated:
                    n_row.append(-1)
                    continue
                nxt = int(t.obs)
                if nxt not in index:
                    index[nxt] = len(index)
                    order.append(nxt)
                n_row.append(index[nxt])
            rewards.append(r_row)
            nexts.append(n_row)
        r = np.array(rewards, dtype=np.float64)
        nxt_idx = np.array(nexts, dtype=np.int64)
        live = nxt_idx >= 0
        safe = np.where(live, nxt_idx, 0)
        q = np.zeros_like(r)
        for sweep in range(1, MAX_SWEEPS + 1):
            v = q.max(axis=1)
            new = r + discount * np.where(live, v[safe], 0.0)
            if np.array_equal(new, q):
                break
            q = new
        return cls(discount, start, index, q, sweep)

    # --- reading it --------------------------------------------------------------------
    def knows(self, obs: int) -> bool:
        return obs in self.index

    def values(self, obs: int) -> np.ndarray:
        return self.q[self.index[obs]]

    def value(self, obs: int, action: int) -> float:
        return float(self.q[self.index[obs], action])

    def best(self, obs: int) -> float:
        return float(self.q[self.index[obs]].max())

    def greedy(self, obs: int) -> int:
        """Q*'s best action, ties to the lowest index (as the test policy)."""
        return int(np.argmax(self.q[self.index[obs]]))

    def is_optimal(self, obs: int, action: int) -> bool:
        return self.value(obs, action) >= self.best(obs) - TIE

    def greedy_path(self, env: PlanningEnv) -> GreedyPath:
        return follow(env, self.greedy, self.start)


def follow(env: PlanningEnv, policy: Any, start: int | None = None) -> GreedyPath:
    """Play ``policy(obs) -> action`` from ``start`` (default ``env.start_obs``)
    through ``env.transition`` until a terminal step or ``scene.max_actions`` actions."""
    obs = int(env.start_obs if start is None else start)
    pairs: list[tuple[int, int]] = []
    rewards: list[float] = []
    success = False
    for _ in range(env.scene.max_actions):
        a = int(policy(obs))
        t = env.transition(obs, a)
        pairs.append((obs, a))
        rewards.append(float(t.reward))
        if t.terminated:
            success = bool(t.success)
            break
        obs = int(t.obs)
    return GreedyPath(tuple(pairs), tuple(rewards), success)


def _greedy_policy(values: LearnedValues, env: PlanningEnv) -> Any:
    """The values' greedy action in a state code (through what it observes there)."""
    return lambda code: values.greedy_action(env.observe(code))


def distance(values: LearnedValues, env: PlanningEnv, discount: float, qstar: QStar | None = None) -> float:
    """The largest ``|Q - Q*|`` over the pairs the greedy policy of ``values`` uses
    from the start (``qstar``'s; a table's unvisited rows count at its ``q_init``)."""
    qs = qstar or QStar.compute(env, discount)
    path = follow(env, _greedy_policy(values, env), qs.start)
    return max(abs(float(values.action_values(env.observe(s))[a]) - qs.value(s, a)) for s, a in path.pairs)


def greedy_optimal(values: LearnedValues, env: PlanningEnv, discount: float, qstar: QStar | None = None) -> bool:
    """Whether the greedy policy of ``values`` succeeds from the start taking a
    Q*-optimal action (within ``TIE``) in every state it passes through."""
    qs = qstar or QStar.compute(env, discount)
    path = follow(env, _greedy_policy(values, env), qs.start)
    return path.success and all(qs.is_optimal(s, a) for s, a in path.pairs)
