"""The function learners' exploration aids (``[learn.network] novelty`` and
``guide``): the egocentric novelty key is checked against the simulator's own
egocentric view (``bin_sight = 3``) over states reached by a breadth-first search,
and the guide table's step against a hand computation."""

from __future__ import annotations

import dataclasses
import random
from collections import deque

import numpy as np
import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.actors.actor import check_actors
from uarm_tui.learn.agents.linear_q import LinearQAgent
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.function_values import N_FEATURES, LinearValues
from uarm_tui.learn.network_config import NetworkConfig
from uarm_tui.learn.novelty import egocentric_key, state_key
from uarm_tui.sim.config import LayoutSpec, SceneConfig
from uarm_tui.sim.factory import make_env

RANDOM = LayoutSpec(object="random", bin="random")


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


def test_the_egocentric_key_sorts_states_as_the_egocentric_view_with_bin_sight_3_does():
    scene = dataclasses.replace(SceneConfig(), actions="relative", observation="features", layout=RANDOM)
    features = make_env(scene)
    view = make_env(dataclasses.replace(scene, observation="egocentric", bin_sight=3)).view
    states = reachable(features, 4000)
    key_to_view: dict[bytes, tuple] = {}
    view_to_key: dict[tuple, bytes] = {}
    for s in states:
        key, digits = egocentric_key(features.features.features(s)), view.digits(s)
        assert key_to_view.setdefault(key, digits) == digits  # the key never joins what the view tells apart
        if not s.terminal:  # the view folds terminal states further (every digit but the place is 0)
            assert view_to_key.setdefault(digits, key) == key  # nor splits what the view joins
    assert len(states) == 4000 and len(key_to_view) < 0.8 * len(states)  # layouts do share keys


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
    cfg = LearnConfig(network=NetworkConfig(novelty="egocentric"))
    agent = LinearQAgent(LinearValues(100, 3, 0.0), cfg)
    a, b = vec(0.5), vec(0.25)  # two states (gripper_x differs), one egocentric key (neither on a face)
    assert egocentric_key(a) == egocentric_key(b) and state_key(a) != state_key(b)
    for obs in (a, b, a):
        agent.learn(obs, 0, -1.0, a, terminated=False)
    assert len(agent.values) == 2
