"""The exact optimum of a scene, found by searching the simulator itself.

Two best-first (A*) searches over the environment's planning interface
(``env.transition``), guided by its admissible ``env.lower_bound``:

* the fewest actions to success (cost 1 per action);
* the best return of any episode, bounding what the rest of an episode can
  still earn from the reward table: the success reward, the first-grasp reward
  if it is still to come, and the best repeatable reward (-1) for every other
  action the lower bound says is needed.

Both are exact because the bounds never underestimate what remains possible;
``exhaustive_shortest`` (plain breadth-first search) cross-checks them in tests.
"""

from __future__ import annotations

import dataclasses
import heapq
from typing import Any

from uarm_tui.errors import UarmError


@dataclasses.dataclass(frozen=True)
class Optimum:
    """The shortest successful action sequence, and the best return of any episode."""

    actions: tuple[int, ...]
    rewards: tuple[float, ...]
    best_return: float
    expanded: int

    @property
    def least_actions(self) -> int:
        return len(self.actions)

    @property
    def shortest_return(self) -> float:
        return sum(self.rewards)


class NoSolution(UarmError):
    """The scene has no successful episode within its action limit: bad input, so
    the CLI reports it in one line with exit status 2."""


def _rewards(env: Any) -> tuple[float, float, float]:
    rules = env.reward_table
    success = max(r.reward for r in rules if r.success)
    grasp = max((r.reward for r in rules if r.name == "first_grasp"), default=0.0)
    repeat = max(r.reward for r in rules if not r.ends and r.name != "first_grasp")
    return success, grasp, repeat


def _search(env: Any, bound: Any, limit: int) -> tuple[tuple[int, ...], tuple[float, ...], int]:
    """Best-first search; returns the first successful path popped, which is
    optimal because ``bound`` never overestimates what a path can still achieve.
    ``bound(obs, transition, return_so_far, depth) -> (priority, key)``: lowest
    priority pops first; a state reached again with no better key is skipped."""
    start = env.start_obs
    n_actions = int(env.action_space.n)
    counter = 0
    heap: list[tuple[float, int, int, int, tuple[int, ...], tuple[float, ...], bool]] = []
    pri, val = bound(start, None, 0.0)
    heapq.heappush(heap, (pri, 0, counter, start, (), (), False))
    best: dict[int, float] = {start: val}
    expanded = 0
    while heap:
        pri, neg_depth, _, obs, acts, rews, done = heapq.heappop(heap)
        if done:
            return acts, rews, expanded
        if len(acts) >= limit:
            continue
        expanded += 1
        for a in range(n_actions):
            t = env.transition(obs, a)
            if t.terminated and not t.success:
                continue
            new_acts, new_rews = acts + (a,), rews + (t.reward,)
            if t.success:
                p, _ = bound(None, None, sum(new_rews), len(new_acts))
                counter += 1
                heapq.heappush(heap, (p, -len(new_acts), counter, -1, new_acts, new_rews, True))
                continue
            o = env.encode(t.state)
            p, key = bound(o, t, sum(new_rews), len(new_acts))
            if best.get(o) is not None and best[o] <= key:
                continue
            best[o] = key
            counter += 1
            heapq.heappush(heap, (p, -len(new_acts), counter, o, new_acts, new_rews, False))
    raise NoSolution(f"the scene cannot be solved: no successful episode within {limit} actions")


def solve(env: Any, max_depth: int | None = None) -> Optimum:
    """The shortest success and the best return from the start state.

    ``env`` needs ``start_obs``, ``transition``, ``encode``, ``lower_bound``,
    ``reward_table`` and ``action_space.n`` (as :class:`PickPlaceEnv` has)."""
    limit = max_depth or env.scene.max_actions
    success, grasp, repeat = _rewards(env)

    def by_length(obs, t, ret, depth=0):
        # minimise depth + lower bound; key to prune: depth (smaller is better)
        h = 0 if obs is None else env.lower_bound(obs)
        return depth + h, depth

    def by_return(obs, t, ret, depth=0):
        if obs is None:
            return -ret, -ret
        state = env.decode(obs)
        h = env.lower_bound(obs)
        grasp_due = not state.holding and not state.grasped and grasp > 0
        upper = ret + success + (grasp if grasp_due else 0.0) + max(h - 1 - grasp_due, 0) * repeat
        return -upper, -ret

    acts, rews, n1 = _search(env, by_length, limit)
    _, best_rews, n2 = _search(env, by_return, limit)
    return Optimum(acts, rews, float(sum(best_rews)), n1 + n2)


def exhaustive_shortest(env: Any, max_depth: int) -> tuple[int, float]:
    """Plain breadth-first search, layer by layer, with no heuristic: the fewest
    actions to success and the best return among successes of that length."""
    layer = {env.start_obs: 0.0}
    for depth in range(1, max_depth + 1):
        nxt: dict[int, float] = {}
        best = None
        for obs, ret in layer.items():
            for a in range(int(env.action_space.n)):
                t = env.transition(obs, a)
                if t.success:
                    best = ret + t.reward if best is None else max(best, ret + t.reward)
                elif not t.terminated:
                    o = env.encode(t.state)
                    nxt[o] = max(nxt.get(o, float("-inf")), ret + t.reward)
        if best is not None:
            return depth, best
        layer = nxt
    raise NoSolution(f"no successful episode within {max_depth} actions")
