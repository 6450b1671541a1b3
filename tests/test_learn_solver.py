"""Searching the simulator: the optimum is 5 actions / +12, the A* heuristic is
admissible, and the uniformly random policy (almost) never succeeds.

One cached environment is shared by the module: the exhaustive searches fill its
exact cache once (the cache's exactness is tested in test_sim_properties.py),
and the whole reachable state space is small (hundreds of states).
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from uarm_tui.learn.solver import NoSolution, exhaustive_shortest, solve
from uarm_tui.sim import PickPlaceEnv, SceneModel


@pytest.fixture(scope="module")
def env(default_env) -> PickPlaceEnv:
    return default_env  # cached, its graph simulated once per run (conftest.py)


@pytest.fixture(scope="module")
def graph(env):
    """Every non-terminal state reachable from the start, with each state's BFS depth
    and, per state, its successors and which of its actions succeed."""
    depth = {env.start_obs: 0}
    succ: dict[int, set[int]] = {}
    wins: dict[int, bool] = {}
    queue = deque([env.start_obs])
    while queue:
        obs = queue.popleft()
        succ[obs], wins[obs] = set(), False
        for a in range(env.action_space.n):
            t = env.transition(obs, a)
            if t.success:
                wins[obs] = True
            elif not t.terminated:
                succ[obs].add(t.obs)
                if t.obs not in depth:
                    depth[t.obs] = depth[obs] + 1
                    queue.append(t.obs)
    return depth, succ, wins


def distances_to_success(succ: dict[int, set[int]], wins: dict[int, bool]) -> dict[int, int]:
    """Exact fewest actions to success from every state (backward BFS over the graph)."""
    pred: dict[int, list[int]] = {o: [] for o in succ}
    for o, nexts in succ.items():
        for n in nexts:
            pred[n].append(o)
    dist = {o: 1 for o, w in wins.items() if w}
    queue = deque(dist)
    while queue:
        o = queue.popleft()
        for p in pred[o]:
            if p not in dist:
                dist[p] = dist[o] + 1
                queue.append(p)
    return dist


def test_exhaustive_search_shortest_success_is_5_actions_returning_12(env):
    assert exhaustive_shortest(env, max_depth=8) == (5, 12.0)
    with pytest.raises(NoSolution):
        exhaustive_shortest(env, max_depth=4)


def test_astar_agrees_with_exhaustive_search(env):
    optimum = solve(env)
    depth, best = exhaustive_shortest(env, max_depth=8)
    assert optimum.least_actions == depth
    assert optimum.shortest_return == best
    assert optimum.best_return == best  # no longer episode can do better
    fresh = PickPlaceEnv(cache=False)  # and the plan really works, with physics on every step
    fresh.reset()
    results = [fresh.step(a) for a in optimum.actions]
    assert [r[1] for r in results] == list(optimum.rewards)
    assert results[-1][2] and results[-1][4]["is_success"]
    assert not any(r[2] for r in results[:-1])


def test_graph_distances_agree_with_search(env, graph):
    depth, succ, wins = graph
    dist = distances_to_success(succ, wins)
    assert dist[env.start_obs] == 5
    assert {o: d for o, d in depth.items() if d == 0} == {env.start_obs: 0}


def test_lower_bound_is_admissible(env, graph):
    """On every reachable state (a superset of what any BFS from the start reaches),
    the heuristic never exceeds the exact remaining number of actions."""
    depth, succ, wins = graph
    dist = distances_to_success(succ, wins)
    assert len(depth) > 100
    too_high = {o: (env.lower_bound(o), d) for o, d in dist.items() if env.lower_bound(o) > d}
    assert too_high == {}
    tight = sum(1 for o, d in dist.items() if env.lower_bound(o) == d)
    assert tight > 0  # and it is not vacuous: somewhere it is exact
    for o in depth:  # from states with no way to succeed, it may say anything
        assert 0 < env.lower_bound(o) <= env.scene.max_actions + 1


def test_terminal_bounds(env):
    m = env.model
    s = m.start_state
    assert m.lower_bound(s._replace(place="in_bin", slot=0, grasped=False)) == 0
    assert m.lower_bound(s._replace(place="toppled", slot=0, grasped=False)) > env.scene.max_actions


def test_random_policy_almost_never_succeeds(env, capsys):
    """The report's benchmark: uniformly random actions, 1,000 episodes."""
    rng = np.random.default_rng(2024)
    episodes, successes, actions = 1_000, 0, 0
    for _ in range(episodes):
        env.reset()
        while True:
            _, _, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
            actions += 1
            if terminated or truncated:
                successes += bool(info["is_success"])
                break
    rate = successes / episodes
    with capsys.disabled():
        print(f"\nrandom policy: {successes} successes in {episodes} episodes ({rate:.1%}), "
              f"{actions / episodes:.2f} actions per episode")
    assert rate < 0.01


def test_cached_graph_matches_fresh_physics(env, graph):
    """A sample of the cached transitions, recomputed with physics in a fresh model."""
    depth, _, _ = graph
    rng = np.random.default_rng(7)
    states = sorted(depth)
    model = SceneModel(cache=False)
    for _ in range(300):
        obs = states[int(rng.integers(len(states)))]
        a = int(rng.integers(env.action_space.n))
        cached = env.transition(obs, a)
        fresh = model.step(env.decode(obs), a)
        assert cached == fresh and cached.info == fresh.info
