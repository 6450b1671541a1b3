"""learn/tried_pairs.py: the tried-pairs memory, against a plain set of (key, action) pairs."""

from __future__ import annotations

import random

import numpy as np

from uarm_tui.learn.novelty import state_key
from uarm_tui.learn.tried_pairs import TriedPairs, tried_key


def _vec(i: int) -> np.ndarray:
    x = np.zeros(23, dtype=np.float32)
    x[0], x[1] = i % 7, i // 7
    return x


def coarse(obs) -> bytes:
    """A key coarser than the state: only the first feature."""
    return np.asarray(obs, dtype=np.float32)[:1].tobytes()


def test_marks_and_masks_agree_with_a_set_of_pairs_through_growth():
    rng = random.Random(0)
    tried = TriedPairs(5, coarse, exact_states=True)
    pairs: set[tuple[bytes, int]] = set()
    exact: set[bytes] = set()
    for _ in range(600):  # 7 coarse keys, up to 200 exact states
        x, a = _vec(rng.randrange(200)), rng.randrange(5)
        k, first = tried.mark(x, a)
        assert first == (state_key(x) not in exact)  # counted by the exact state, not the coarse key
        exact.add(state_key(x))
        pairs.add((coarse(x), a))
        assert k == tried.state_id(x)
    for i in range(200):
        x = _vec(i)
        expected = [(coarse(x), a) not in pairs for a in range(5)]
        assert tried.untried(tried.state_id(x)).tolist() == expected


def test_ids_are_stable_as_the_array_grows_and_masks_are_one_lookup():
    tried = TriedPairs(3, state_key, exact_states=False)
    xs = [_vec(i) for i in range(100)]  # more ids than the first allocation (16)
    ids = [tried.state_id(x) for x in xs]
    assert ids == list(range(100)) and tried.capacity >= 100
    for x in xs[::3]:
        tried.mark(x, 1)
    mask = tried.untried_mask(np.array(ids))
    assert mask[:, 1].tolist() == [i % 3 != 0 for i in range(100)] and mask[:, [0, 2]].all()


def test_first_by_key_when_the_keys_are_the_states():
    tried = TriedPairs(2, state_key, exact_states=False)
    assert tried.mark(_vec(1), 0) == (0, True)
    assert tried.mark(_vec(1), 1) == (0, False)
    tried.mark_elsewhere([(tried_key(_vec(2)), 1)])  # another actor's: tried here too, so no longer first
    assert tried.untried(tried.state_id(_vec(2))).tolist() == [True, False]
    assert tried.mark(_vec(2), 0)[1] is False
