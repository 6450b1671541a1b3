"""Which (state, action) pairs a function learner has tried, keyed as ``[learn.network] novelty`` counts states.

The memory behind the untried-first optimism (docs/learners.md); in memory only, never saved."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Callable

import numpy as np

from uarm_tui.learn.novelty import state_key


def tried_key(obs: Any) -> bytes:
    """What names an observation's state between processes (its float32 bytes;
    the receiver derives its novelty key from them)."""
    return state_key(obs)


class TriedPairs:
    """A small integer id per distinct novelty key (a row of the tried array, and what a
    replay buffer keeps per transition so a minibatch's masks are one lookup), and per
    id which actions were tried. ``exact_states``: count the exact states first tried
    (``states_first_tried``) by their own bytes, when the keys are coarser than states."""

    def __init__(self, n_actions: int, key: Callable[[Any], bytes], exact_states: bool) -> None:
        self.n_actions = n_actions
        self._key = key
        self._ids: dict[bytes, int] = {}  # novelty key -> state id
        self._tried = np.zeros((0, n_actions), dtype=np.uint8)  # per id: 1 where the pair was tried
        self._exact: set[bytes] | None = set() if exact_states else None

    @property
    def capacity(self) -> int:
        """Rows allocated (at least the ids handed out; grows by half again)."""
        return len(self._tried)

    def state_id(self, obs: Any) -> int:
        return self._id_of_key(self._key(obs))

    def _id_of_key(self, key: bytes) -> int:
        k = self._ids.get(key)
        if k is None:
            k = self._ids[key] = len(self._ids)
            if k == len(self._tried):  # grow by half again: amortised, bounded by the states seen
                more = len(self._tried) // 2 + 16
                self._tried = np.concatenate([self._tried, np.zeros((more, self.n_actions), np.uint8)])
        return k

    def mark(self, obs: Any, action: int) -> tuple[int, bool]:
        """Mark ``action`` tried in ``obs``: ``(state id, first)``, ``first`` when no pair
        of this state was tried before (by its key; with ``exact_states``, its bytes)."""
        k = self.state_id(obs)
        if self._exact is None:
            first = not self._tried[k].any()
        else:
            exact = state_key(obs)
            first = exact not in self._exact
            self._exact.add(exact)
        self._tried[k, action] = 1
        return k, first

    def mark_elsewhere(self, pairs: Sequence[tuple[bytes, int]]) -> None:
        """Mark pairs another actor tried (``(tried_key(obs), action)``)."""
        for key, action in pairs:
            k = self._id_of_key(self._key(np.frombuffer(key, dtype=np.float32)))  # first: it may grow the array
            self._tried[k, action] = 1

    def untried(self, k: int) -> np.ndarray:
        """Booleans per action: never tried in the state of id ``k``."""
        return self._tried[k] == 0

    def untried_mask(self, ids: np.ndarray) -> np.ndarray:
        """``(len(ids), n_actions)`` booleans: never tried in the state of each id."""
        return self._tried[ids] == 0
