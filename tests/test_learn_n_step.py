"""n-step returns against the textbook definition computed straight from a whole episode."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from uarm_tui.learn.n_step import NStepReturns


def reference(rewards: list[float], n: int, discount: float, terminated: bool) -> list[tuple[int, float, int, bool, int]]:
    """Per start t: (t, G_t^(k), index of the state reached, terminated there, k) with k = min(n, T - t)."""
    T = len(rewards)
    out = []
    for t in range(T):
        k = min(n, T - t)
        g = sum(discount**i * rewards[t + i] for i in range(k))
        out.append((t, g, t + k, terminated and t + k == T, k))
    return out


@settings(max_examples=200, deadline=None)
@given(
    rewards=st.lists(st.sampled_from([-10.0, -3.0, -1.0, 5.0, 10.0]), min_size=1, max_size=12),
    n=st.integers(1, 6),
    discount=st.sampled_from([0.0, 0.5, 0.8, 0.99, 1.0]),
    terminated=st.booleans(),
)
def test_transitions_equal_the_definition(rewards, n, discount, terminated):
    acc = NStepReturns(n, discount)
    got = []
    for t, r in enumerate(rewards):
        last = t == len(rewards) - 1
        got += acc.add(t, t % 3, r, t + 1, terminated and last)
    if not terminated:
        got += acc.end_episode(len(rewards))
    assert acc.pending == 0
    want = reference(rewards, n, discount, terminated)
    assert [(x.obs, x.next_obs, x.terminated, x.steps) for x in got] == [(t, s, d, k) for t, _, s, d, k in want]
    assert [x.action for x in got] == [t % 3 for t, *_ in want]
    for x, (_, g, *_rest) in zip(got, want):
        assert math.isclose(x.reward, g, rel_tol=1e-12, abs_tol=1e-12)


def test_one_step_is_the_transition_itself():
    acc = NStepReturns(1, 0.8)
    (x,) = acc.add("s", 2, -1.0, "s2", False)
    assert (x.obs, x.action, x.reward, x.next_obs, x.terminated, x.steps) == ("s", 2, -1.0, "s2", False, 1)


def test_nothing_is_emitted_before_n_steps_unless_the_episode_ends():
    acc = NStepReturns(3, 0.8)
    assert acc.add(0, 0, -1.0, 1, False) == []
    assert acc.add(1, 0, -1.0, 2, False) == []
    assert len(acc.add(2, 0, 5.0, 3, False)) == 1
    assert acc.pending == 2
