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

With random layouts each layout is its own problem: ``solve(env, layout=k)``
solves one from its start, ``solve_layouts(env)`` every one, once. A
``progress`` callable, if given, hears about the search as it goes (a large
scene can take seconds): at the start of each layout and after every expanded
state (each one is at most ``action_space.n`` simulated actions).
"""

from __future__ import annotations

import dataclasses
import heapq
from typing import TYPE_CHECKING, Any, Callable, Sequence

from uarm_tui.errors import UarmError
from uarm_tui.sim.interface import FastPlanningEnv

if TYPE_CHECKING:  # types only: learn reaches the simulator through the environment
    from uarm_tui.sim.interface import LayoutInfo, PlanningEnv, TransitionResult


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


@dataclasses.dataclass(frozen=True)
class LayoutOptimum:
    """One layout's exact optimum (``solve_layouts``)."""

    index: int
    object: tuple[float, float]
    bin: tuple[float, float]
    optimum: Optimum

    @property
    def least_actions(self) -> int:
        return self.optimum.least_actions

    @property
    def best_return(self) -> float:
        return self.optimum.best_return


@dataclasses.dataclass(frozen=True)
class SolveProgress:
    """Where a solve is: layout ``layout`` (0-based) of ``layouts``, ``solved`` of
    them finished, ``expanded`` states expanded in the current one so far."""

    layout: int
    layouts: int
    solved: int
    expanded: int


OnSolveProgress = Callable[[SolveProgress], None]  # the callback a solve reports through


def _rewards(env: PlanningEnv) -> tuple[float, float, float]:
    rules = env.reward_table
    success = max(r.reward for r in rules if r.success)
    grasp = max((r.reward for r in rules if r.name == "first_grasp"), default=0.0)
    repeat = max(r.reward for r in rules if not r.ends and r.name != "first_grasp")
    return success, grasp, repeat


def _search(
    env: PlanningEnv, bound: Any, limit: int, start: int, tick: Callable[[int], None] | None = None
) -> tuple[tuple[int, ...], tuple[float, ...], int]:
    """Best-first search; returns the first successful path popped, which is
    optimal because ``bound`` never overestimates what a path can still achieve.
    ``bound(obs, transition, return_so_far, depth) -> (priority, key)``: lowest
    priority pops first; a state reached again with no better key is skipped.

    Where the environment can predict an action's outcome without physics
    (``predict_transitions``: exact unless the action makes a contact, which
    always ends in failure), edges are evaluated lazily: each is queued with its
    predicted child's priority and simulated (``plan_transition``) only when it
    comes up, so actions that cannot lie on an optimal path are never simulated.
    The queue order is the eager search's, so the result is the same."""
    n_actions = int(env.action_space.n)
    fast = isinstance(env, FastPlanningEnv)
    step: Callable[[int, int], TransitionResult | None] = env.plan_transition if fast else env.transition
    predict: Callable[[int], Sequence[TransitionResult]] | None = env.predict_transitions if fast else None
    counter = 0
    # (priority, -depth, counter, obs, actions, rewards, kind, parent, action)
    heap: list[tuple[float, int, int, int, tuple[int, ...], tuple[float, ...], int, int, int]] = []
    pri, val = bound(start, None, 0.0)
    heapq.heappush(heap, (pri, 0, counter, start, (), (), _NODE, -1, -1))
    best: dict[int, float] = {start: val}
    expanded = 0
    while heap:
        pri, neg_depth, count, obs, acts, rews, kind, parent, action = heapq.heappop(heap)
        if kind == _DONE:
            return acts, rews, expanded
        if kind == _EDGE:  # simulate it now: a contact (always a failure) drops it
            t = step(parent, action)
            if t is None or (t.terminated and not t.success):
                continue
            if t.success:
                heapq.heappush(heap, (pri, neg_depth, count, -1, acts, rews, _DONE, -1, -1))
                continue
            key = bound(obs, t, sum(rews), len(acts))[1]
            if best.get(obs) is not None and best[obs] <= key:
                continue
            best[obs] = key  # and expand it now: the eager search's node would pop here
        if len(acts) >= limit:
            continue
        expanded += 1
        if tick is not None:
            tick(expanded)
        outcomes = [step(obs, a) for a in range(n_actions)] if predict is None else predict(obs)
        for a, t in enumerate(outcomes):
            if t is None or (t.terminated and not t.success):
                continue
            new_acts, new_rews = acts + (a,), rews + (t.reward,)
            counter += 1
            if t.success:
                p, _ = bound(None, None, sum(new_rews), len(new_acts))
                kind = _DONE if predict is None else _EDGE
                heapq.heappush(heap, (p, -len(new_acts), counter, -1, new_acts, new_rews, kind, obs, a))
                continue
            o = t.obs
            p, key = bound(o, t, sum(new_rews), len(new_acts))
            if best.get(o) is not None and best[o] <= key:
                continue
            if predict is None:
                best[o] = key
            heapq.heappush(heap, (p, -len(new_acts), counter, o, new_acts, new_rews, _NODE if predict is None else _EDGE, obs, a))
    raise NoSolution(f"the scene cannot be solved: no successful episode within {limit} actions")


_NODE, _EDGE, _DONE = 0, 1, 2


def solve(
    env: PlanningEnv,
    max_depth: int | None = None,
    *,
    layout: int | None = None,
    progress: OnSolveProgress | None = None,
) -> Optimum:
    """The shortest success and the best return from the start state (of layout
    ``layout``; by default ``env.start_obs``, layout 0).

    ``env`` needs ``start_obs`` (or ``layout_start_obs``), ``transition``,
    ``decode``, ``lower_bound``, ``reward_table`` and ``action_space.n`` (as
    :class:`PickPlaceEnv` has)."""
    return _solve_one(env, max_depth, layout, progress, 0, 1)


def solve_layouts(env: PlanningEnv, max_depth: int | None = None, progress: OnSolveProgress | None = None) -> tuple[LayoutOptimum, ...]:
    """Every layout's optimum, in layout order (one entry for a fixed scene).
    Raises :class:`NoSolution` naming the first layout that has none."""
    layouts: tuple[LayoutInfo, ...] = env.layouts
    out = []
    for info in layouts:
        k = info["index"]
        opt = _solve_one(env, max_depth, k, progress, k, len(layouts))
        out.append(LayoutOptimum(k, tuple(info["object"]), tuple(info["bin"]), opt))  # type: ignore[arg-type]
    if progress is not None:
        progress(SolveProgress(len(layouts), len(layouts), len(layouts), 0))
    return tuple(out)


def _solve_one(
    env: PlanningEnv, max_depth: int | None, layout: int | None, progress: OnSolveProgress | None, index: int, total: int
) -> Optimum:
    limit = max_depth or env.scene.max_actions
    success, grasp, repeat = _rewards(env)
    start = env.start_obs if layout is None else env.layout_start_obs(layout)
    tick = None
    if progress is not None:
        progress(SolveProgress(index, total, index, 0))
        done = [0]

        def tick(expanded: int) -> None:
            progress(SolveProgress(index, total, index, done[0] + expanded))

    decode = env.decode

    def by_length(obs, t, ret, depth=0):
        # minimise depth + lower bound; key to prune: depth (smaller is better)
        h = 0 if obs is None else env.lower_bound(obs)
        return depth + h, depth

    def by_return(obs, t, ret, depth=0):
        if obs is None:
            return -ret, -ret
        state = decode(obs)
        h = env.lower_bound(obs)
        grasp_due = not state.holding and not state.grasped and grasp > 0
        upper = ret + success + (grasp if grasp_due else 0.0) + max(h - 1 - grasp_due, 0) * repeat
        return -upper, -ret

    try:
        acts, rews, n1 = _search(env, by_length, limit, start, tick)
        if progress is not None:
            done[0] = n1
        _, best_rews, n2 = _search(env, by_return, limit, start, tick)
    except NoSolution as exc:
        if layout is None or len(env.layouts) == 1:
            raise
        raise NoSolution(f"layout {layout}: {exc.problem}") from None
    return Optimum(acts, rews, float(sum(best_rews)), n1 + n2)


def exhaustive_shortest(env: PlanningEnv, max_depth: int, layout: int | None = None) -> tuple[int, float]:
    """Plain breadth-first search, layer by layer, with no heuristic: the fewest
    actions to success and the best return among successes of that length."""
    layer = {env.start_obs if layout is None else env.layout_start_obs(layout): 0.0}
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
