"""The function learners' exploration aids (``[learn.network] novelty`` and
``guide``): the egocentric novelty key is checked against the simulator's own
egocentric view, built on its own, over states reached by a breadth-first search
(and another ``bin_sight`` against the positions), and the guide table's step
against a hand computation."""

from __future__ import annotations

import dataclasses
import functools
import random
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.actors.actor import check_actors
from uarm_tui.learn.agents.linear_q import LinearQAgent
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.function_values import N_FEATURES, LinearValues
from uarm_tui.learn.network_config import EGOCENTRIC, LOCAL, LOCAL_REACH, NetworkConfig
from uarm_tui.learn.novelty import novelty_key, state_key
from uarm_tui.sim.config import LayoutSpec, SceneConfig
from uarm_tui.sim.factory import load_scene, make_env as fresh_env

RANDOM = LayoutSpec(object="random", bin="random")


@functools.lru_cache(maxsize=None)
def make_env(scene: SceneConfig):
    """One environment per scene for the module: the searches below read its model's states
    and features and never step it, so a model another test explored gives the same states."""
    return fresh_env(scene)


def reachable(env, limit: int) -> list:
    """Up to ``limit`` states, breadth first from every layout's start, through the model."""
    model = env.model
    starts = [model.start_state_of(k) for k in range(len(env.layouts))]
    seen, queue, out = set(starts), deque(starts), []
    while queue and len(out) < limit:
        s = queue.popleft()
        out.append(s)
        if s.terminal:
            continue
        for a in range(env.action_space.n):
            t = model.step(s, a).state
            if t not in seen:
                seen.add(t)
                queue.append(t)
    return out


def _features_scene(bin_sight: int) -> SceneConfig:
    return dataclasses.replace(SceneConfig(), actions="relative", observation="features", layout=RANDOM, bin_sight=bin_sight)


def test_a_feature_vector_names_its_state_and_the_simulator_inverts_it():
    env = make_env(_features_scene(0))
    states = reachable(env, 3000)
    assert all(env.features.state_of(env.features.features(s)) == s for s in states)


def test_the_egocentric_key_sorts_states_as_the_egocentric_view_of_the_same_bin_sight_does():
    features = make_env(_features_scene(3))
    view = make_env(dataclasses.replace(_features_scene(3), observation="egocentric")).view  # built on its own
    key = novelty_key(EGOCENTRIC, features)
    states = reachable(features, 4000)
    key_to_view: dict[bytes, tuple] = {}
    view_to_key: dict[tuple, bytes] = {}
    for s in states:
        k, digits = key(features.features.features(s)), view.digits(s)
        assert key_to_view.setdefault(k, digits) == digits  # the key never joins what the view tells apart
        assert view_to_key.setdefault(digits, k) == k  # nor splits what the view joins
    assert len(states) == 4000 and len(key_to_view) < 0.8 * len(states)  # layouts do share keys


def _bin_out_of_sight(env, s, sight: int) -> bool:
    """From the positions themselves: the bin's centre more than ``sight`` steps from the gripper along x or y."""
    gx, gy, _ = env.lattice.cell_point(s.gripper)
    bx, by = env.model.bins[s.bin]
    return max(abs(bx - gx), abs(by - gy)) > sight * env.scene.step + 1e-9


def test_another_bin_sight_gives_other_keys_exactly_where_the_bin_is_out_of_sight():
    near, always = make_env(_features_scene(3)), make_env(_features_scene(0))
    k3, k0 = novelty_key(EGOCENTRIC, near), novelty_key(EGOCENTRIC, always)
    states = [s for s in reachable(always, 4000) if not s.terminal]
    by3: dict[bytes, list] = {}
    for s in states:
        by3.setdefault(k3(always.features.features(s)), []).append(s)
    joined = 0
    for group in by3.values():
        seen_always = {k0(always.features.features(s)) for s in group}
        if len(seen_always) > 1:  # bin_sight 3 joins what always seeing the bin tells apart ...
            joined += 1
            assert all(not s.holding and _bin_out_of_sight(always, s, 3) for s in group)  # ... only out of sight
    assert joined > 0
    for s in states:  # and within sight (or holding), the two sights agree on where the bin is
        if s.holding or not _bin_out_of_sight(always, s, 3):
            assert near.seen_from_gripper(near.features.features(s)) == always.seen_from_gripper(always.features.features(s))


def _object_steps(env, s) -> tuple[int, int] | None:
    """From the positions themselves: a standing object's offset from the gripper in whole steps (None: held or ended)."""
    if s.terminal or s.holding:
        return None
    gx, gy, _ = env.lattice.cell_point(s.gripper)
    ox, oy = env.lattice.xy_point(s.slot)
    return round((ox - gx) / env.scene.step), round((oy - gy) / env.scene.step)


def test_the_local_key_sees_an_object_beyond_reach_as_if_it_stood_reach_steps_away():
    """Independently: the state with its object moved (along each axis) to at most
    LOCAL_REACH steps from the gripper, seen by the plain egocentric key."""
    env = make_env(load_scene(Path(__file__).parents[1] / "scenes" / "wide-features.toml"))  # 9 x 5 xy: offsets to 4
    ego, local = novelty_key(EGOCENTRIC, env), novelty_key(LOCAL, env)
    lat, clip = env.lattice, lambda d: max(-LOCAL_REACH, min(LOCAL_REACH, d))  # noqa: E731
    beyond = [0, 0]
    for s in reachable(env, 4000):
        steps = _object_steps(env, s)
        if steps is None:
            assert local(env.features.features(s)) == ego(env.features.features(s))
            continue
        ix, iy, _ = lat.cell_indices(s.gripper)
        moved = s._replace(slot=lat.xy_cell(ix + clip(steps[0]), iy + clip(steps[1])))
        assert local(env.features.features(s)) == ego(env.features.features(moved))
        for axis in (0, 1):
            beyond[axis] += abs(steps[axis]) > LOCAL_REACH
    assert min(beyond) > 0  # both axes had objects beyond reach


def test_the_egocentric_key_needs_the_environment():
    agent = LinearQAgent(LinearValues(100, 3, 0.0), LearnConfig(network=NetworkConfig(novelty=EGOCENTRIC)))
    with pytest.raises(RuntimeError, match="make_agent"):
        agent.state_id(vec(0.5))


def test_the_state_key_is_the_exact_state():
    scene = dataclasses.replace(SceneConfig(), actions="relative", observation="features", layout=RANDOM)
    env = make_env(scene)
    states = reachable(env, 1500)
    assert len({state_key(env.features.features(s)) for s in states}) == len(states)


def vec(*head: float) -> np.ndarray:
    out = np.zeros(N_FEATURES, dtype=np.float32)
    out[: len(head)] = head
    return out


def test_the_guide_table_takes_the_q_learning_step_and_picks_the_behaviour():
    cfg = LearnConfig(discount=0.8, learn_rate=0.5, q_init=0.0, network=NetworkConfig(guide=1.0, untried_first=True))
    agent = LinearQAgent(LinearValues(100, 3, 0.0), cfg)
    agent.values.bias[:] = [5.0, 0.0, 0.0]  # the network prefers action 0 ...
    x, x2 = vec(0.5), vec(-0.5)
    agent.learn(x, 0, -1.0, x2, terminated=False)  # guide[x, 0] = 0 + 0.5 (-1 + 0.8 * 0 - 0) = -0.5
    agent.learn(x2, 2, 4.0, x, terminated=False)  # guide[x2, 2] = 0.5 (4 + 0.8 * max(-0.5, 0, 0)) = 2
    agent.learn(x, 1, -1.0, x2, terminated=False)  # guide[x, 1] = 0.5 (-1 + 0.8 * 2) = 0.3
    agent.learn(x2, 0, -10.0, x, terminated=True)  # guide[x2, 0] = 0.5 (-10) = -5
    np.testing.assert_allclose(agent._guide[agent.state_id(x)], [-0.5, 0.3, 0.0])
    np.testing.assert_allclose(agent._guide[agent.state_id(x2)], [-5.0, 0.0, 2.0])
    rng = random.Random(0)
    agent.begin_episode()
    action, explored = agent.act(x, 0.0, rng)  # ... the guide picks action 1
    assert (action, explored) == (1, True)
    assert agent.greedy(x) == 0  # the test policy reads the network alone


@pytest.mark.parametrize("share, guided", [(0.5, "0101010101"), (0.25, "0001000100"), (0.0, "0000000000"), (1.0, "1111111111")])
def test_the_guide_plays_its_share_of_episodes_evenly(share, guided):
    agent = LinearQAgent(LinearValues(100, 3, 0.0), LearnConfig(network=NetworkConfig(guide=share)))
    played = ""
    for _ in range(10):
        agent.begin_episode()
        played += "1" if agent._guided else "0"
    assert played == guided


def test_actors_refuse_the_guide_in_one_line():
    learn = LearnConfig(actors=2, network=NetworkConfig(guide=0.5))
    with pytest.raises(UarmError, match="guide = 0 to use actors"):
        check_actors("dqn", learn)
    check_actors("dqn", LearnConfig(actors=2))


def test_learnt_from_counts_exact_states_whatever_the_novelty_key():
    from uarm_tui.learn.agents import make_agent

    env = make_env(_features_scene(3))
    agent = make_agent("linear-q", None, LearnConfig(network=NetworkConfig(novelty="egocentric")), env)
    key, first = novelty_key(EGOCENTRIC, env), {}
    for s in reachable(env, 2000):
        x = env.features.features(s)
        if not s.terminal and first.setdefault(key(x), x) is not x:
            a, b = first[key(x)], x  # two states, one egocentric key
            break
    assert key(a) == key(b) and state_key(a) != state_key(b)
    for obs in (a, b, a):
        agent.learn(obs, 0, -1.0, a, terminated=False)
    assert len(agent.values) == 2
