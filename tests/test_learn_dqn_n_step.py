"""dqn's replayed n-step transitions against the definition of Watkins's n-step return,
computed here from the episodes as they were played."""

from __future__ import annotations

import random

import numpy as np
import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.function_values import N_FEATURES, NetworkValues
from uarm_tui.learn.network_config import NetworkConfig

torch = pytest.importorskip("torch")

from uarm_tui.learn.agents.dqn import DQNAgent  # noqa: E402


def state(i: int) -> np.ndarray:
    x = np.zeros(N_FEATURES, dtype=np.float32)
    x[0], x[1] = i % 7 / 7, i // 7 / 7
    return x


def play(n_step: int, seed: int):
    """Episodes of a made-up chain (some terminated, some cut short), through act and learn."""
    net = NetworkConfig(hidden_units=4, hidden_layers=1, learning_starts=10**6, n_step=n_step)
    agent = DQNAgent(NetworkValues(100, 4, net, seed), LearnConfig(discount=0.8, network=net))
    rng, world = random.Random(seed), random.Random(seed + 1)
    episodes = []
    for _ in range(12):
        agent.begin_episode()
        s, steps = world.randrange(40), []
        length, terminates = world.randint(1, 9), world.random() < 0.5
        for t in range(length):
            action, explored = agent.act(state(s), 0.4, rng)
            nxt = (s * 3 + action + 1) % 40
            reward = world.choice([-1.0, -3.0, 5.0, 10.0, -10.0])
            done = terminates and t == length - 1
            agent.learn(state(s), action, reward, state(nxt), done)
            steps.append((s, action, reward, nxt, done, explored))
            s = nxt
        episodes.append(steps)
    agent.begin_episode()  # stores the last episode's rest, as the next episode would
    return agent, episodes


def watkins(episodes, n: int, gamma: float):
    """Per start t: the return up to the first of n steps, the episode's end, or the next
    exploratory action; then where it bootstraps, whether it terminated there, gamma^k."""
    out = []
    for steps in episodes:
        T = len(steps)
        for t in range(T):
            j = t + 1
            while j < T and j - t < n and not steps[j][5]:
                j += 1
            ret = sum(gamma ** (i - t) * steps[i][2] for i in range(t, j))
            out.append((steps[t][0], steps[t][1], ret, steps[j - 1][3], steps[j - 1][4] and j == T, gamma ** (j - t)))
    return out


@pytest.mark.parametrize("n_step", [2, 3, 5])
@pytest.mark.parametrize("seed", [0, 1])
def test_stored_transitions_are_watkins_n_step_returns(n_step, seed):
    agent, episodes = play(n_step, seed)
    want = watkins(episodes, n_step, 0.8)
    assert any(e for steps in episodes for *_, e in steps[1:])  # some cuts are exercised
    assert any(w[5] < 0.8 - 1e-9 for w in want)  # and returns of more than one step
    buf = agent.buffer
    assert buf.stored == len(want)
    a = buf._arrays
    for i, (s, action, ret, nxt, done, boot) in enumerate(want):
        np.testing.assert_array_equal(a["obs"][i], state(s))
        np.testing.assert_array_equal(a["next_obs"][i], state(nxt))
        assert a["action"][i] == action
        assert a["reward"][i] == pytest.approx(ret, rel=1e-6)
        assert bool(a["done"][i]) == done
        assert buf.bootstrap[i] == pytest.approx(boot, rel=1e-6)


def test_one_step_keeps_no_bootstrap_column():
    agent, episodes = play(1, 0)
    assert agent.buffer.bootstrap is None
    assert agent.buffer.stored == sum(len(s) for s in episodes)
