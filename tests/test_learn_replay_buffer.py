"""learn/replay_buffer.py: the ring, the bounds, the uniform and the prioritized draw
(against the definition, over many draws), and the documented bytes a transition."""

from __future__ import annotations

import math
import random
import re
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.learn.replay_buffer import (
    MAX_REPLAY_BYTES, PRIORITY_FLOOR, PrioritizedReplayBuffer, ReplayBuffer, transition_bytes,
)

ROOT = Path(__file__).resolve().parent.parent
N = 23  # the feature vector's length


def _fill(buffer: ReplayBuffer, count: int) -> None:
    for k in range(count):
        x = np.full(N, k, dtype=np.float64)
        buffer.add(x, k % 5, -1.0 * k, x + 1, k % 7 == 0, 1000 + k)


def test_the_ring_keeps_the_last_capacity_transitions():
    buffer = ReplayBuffer(4, N)
    _fill(buffer, 6)
    assert len(buffer) == 4 and buffer.stored == 6
    batch = buffer.sample(200, random.Random(0))
    # slots 0, 1 hold transitions 4, 5 (overwritten); 2, 3 still hold 2, 3
    assert set(batch.obs[:, 0].tolist()) == {4.0, 5.0, 2.0, 3.0}
    k = batch.obs[:, 0].astype(int)
    assert (batch.next_obs[:, 0] == k + 1).all() and (batch.action == k % 5).all()
    assert (batch.reward == -k).all() and (batch.done == (k % 7 == 0)).all() and (batch.next_id == 1000 + k).all()
    assert (batch.weights == 1).all()


def test_a_buffer_too_large_is_refused_before_anything_is_allocated():
    too_many = MAX_REPLAY_BYTES // transition_bytes(N, True) + 1
    with pytest.raises(ValueError, match="bytes"):
        PrioritizedReplayBuffer(too_many, N, 0.6, 0.4)
    with pytest.raises(ValueError):
        ReplayBuffer(0, N)


def test_the_same_generator_draws_the_same_minibatch():
    a, b = PrioritizedReplayBuffer(50, N, 0.6, 0.4), PrioritizedReplayBuffer(50, N, 0.6, 0.4)
    for buffer in (a, b):
        _fill(buffer, 50)
        buffer.update_priorities(np.arange(50), np.linspace(0, 3, 50))
    x, y = a.sample(64, random.Random("s")), b.sample(64, random.Random("s"))
    assert (x.indices == y.indices).all() and (x.weights == y.weights).all()


def test_a_new_transition_gets_the_largest_priority_held():
    buffer = PrioritizedReplayBuffer(8, N, 0.6, 0.4)
    _fill(buffer, 3)
    assert buffer.priority[:3].tolist() == [1.0, 1.0, 1.0]  # an empty buffer's first: 1
    buffer.update_priorities(np.array([0, 1, 2]), np.array([0.0, -4.0, 2.0]))
    assert buffer.priority[:3].tolist() == [PRIORITY_FLOOR, 4.0 + PRIORITY_FLOOR, 2.0 + PRIORITY_FLOOR]
    _fill(buffer, 1)
    assert buffer.priority[3] == 4.0 + PRIORITY_FLOOR


def test_prioritized_draws_follow_priority_to_the_alpha_within_the_binomial_bound():
    """Empirical frequencies against p_i^alpha / sum p^alpha (computed here from the
    definition, not from the buffer), each within 5 binomial standard deviations."""
    alpha, beta, held = 0.6, 0.4, 6
    errors = np.array([0.0, 0.5, 1.0, 2.0, 4.0, 8.0])
    buffer = PrioritizedReplayBuffer(held, N, alpha, beta)
    _fill(buffer, held)
    buffer.update_priorities(np.arange(held), errors)
    expected = (errors + PRIORITY_FLOOR) ** alpha
    expected /= expected.sum()
    rng, draws, batch = random.Random(7), 0, 500
    counts = np.zeros(held)
    for _ in range(80):
        mb = buffer.sample(batch, rng)
        counts += np.bincount(mb.indices, minlength=held)
        draws += batch
        # importance weights: (held * P(i))^-beta over the batch's largest
        w = (held * expected[mb.indices]) ** -beta
        np.testing.assert_allclose(mb.weights, w / w.max(), rtol=1e-5)
    for i in range(held):
        sd = math.sqrt(draws * expected[i] * (1 - expected[i]))
        assert abs(counts[i] - draws * expected[i]) <= 5 * sd, (i, counts[i], draws * expected[i])


def test_uniform_draws_are_uniform_within_the_binomial_bound():
    held = 5
    buffer = ReplayBuffer(held, N)
    _fill(buffer, held)
    rng, draws = random.Random(3), 20_000
    counts = np.bincount(buffer.sample(draws, rng).indices, minlength=held)
    sd = math.sqrt(draws * (1 / held) * (1 - 1 / held))
    assert (np.abs(counts - draws / held) <= 5 * sd).all()


@pytest.mark.parametrize("prioritized", [False, True])
def test_the_bytes_a_transition_the_docs_quote_are_the_arrays_real_bytes(prioritized):
    buffer = PrioritizedReplayBuffer(10, N, 0.6, 0.4) if prioritized else ReplayBuffer(10, N)
    real = buffer.nbytes // 10
    assert real == transition_bytes(N, prioritized)
    docs = (ROOT / "docs" / "learners.md").read_text()
    quoted = re.search(r"transitions the buffer keeps \((\d+) bytes each, (\d+) without `prioritized`: ([\d.]+) MB", docs)
    assert quoted, "docs/learners.md's replay_size row"
    assert int(quoted.group(2 if not prioritized else 1)) == real
    if prioritized:  # the default
        assert float(quoted.group(3)) == round(20_000 * real / 1e6, 1)
    dqn = (ROOT / "uarm_tui" / "learn" / "agents" / "dqn.py").read_text()
    said = re.search(r"(\d+) bytes a transition, (\d+) prioritized", dqn)
    assert said and int(said.group(2 if prioritized else 1)) == real
