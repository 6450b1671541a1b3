"""What the function-approximation learners share: epsilon-greedy over computed values.

``linear-q`` and ``dqn`` see the feature observation (a float vector, see
``uarm_tui/sim/features.py``) and keep no table: their values are a function of
the features, so a state never visited still has values, and what is learned in
one layout carries to states that look alike in another. They offer the values
protocol themselves (``action_values``, ``greedy_action``, ``has_values``,
``n_actions``: ``agent.values is agent``) and save their parameters as named
arrays (``to_arrays`` / ``load_arrays``).
"""

from __future__ import annotations

import random
from typing import Any, Callable, Optional

import numpy as np

from uarm_tui.learn.config import LearnConfig


class FunctionAgent:
    """Epsilon-greedy on ``action_values``: a random action with probability
    epsilon (counted as exploration, as for the tables), else the greedy one
    (ties to the lowest action, as the test policy). A terminal step never
    bootstraps; a truncated one does."""

    name = ""
    kind = ""  # the saved file's ``kind``: what :meth:`load_arrays` reads
    choices_replayable = True  # act() is a function of (values, epsilon, generator)

    def __init__(self, n_features: int, n_actions: int, config: LearnConfig, seed: int) -> None:
        self.n_features = int(n_features)
        self._n_actions = int(n_actions)
        self.config = config
        self.seed = int(seed)
        self.epsilon = 0.0
        self.update_hook: Optional[Callable[..., None]] = None  # tables only: no per-pair updates here
        self.values = self
        self._tried: dict[bytes, bytearray] = {}  # untried-first exploration: which actions each state has seen
        self._rng = random.Random(f"uarm-tui:{self.name}:{self.seed}")  # until act() hands over the episode's

    @property
    def n_actions(self) -> int:
        return self._n_actions

    # --- the values protocol -----------------------------------------------------------
    def action_values(self, obs: Any) -> np.ndarray:
        raise NotImplementedError

    def greedy_action(self, obs: Any) -> int:
        return int(np.argmax(self.action_values(obs)))

    def has_values(self, obs: Any) -> bool:
        """A function has values everywhere (nothing is "unvisited")."""
        return True

    # --- the training loop's calls -----------------------------------------------------
    def begin_episode(self) -> None:
        """Nothing is deferred between episodes."""

    def flush(self) -> None:
        """Nothing is deferred: every update is applied when it is made."""

    def act(self, obs: Any, epsilon: float, rng: random.Random) -> tuple[int, bool]:
        """A random action with probability epsilon; else the best of
        :meth:`behaviour_values` (random ties). ``explored``: not the test policy's action."""
        self.epsilon = epsilon
        self._rng = rng  # the episode's generator: dqn draws its minibatches from it
        if rng.random() < epsilon:
            return rng.randrange(self._n_actions), True
        values = self.behaviour_values(obs)
        best = values.max()
        ties = np.flatnonzero(values == best)
        action = int(ties[rng.randrange(len(ties))]) if len(ties) > 1 else int(ties[0])
        return action, action != self.greedy_action(obs)

    def behaviour_values(self, obs: Any) -> np.ndarray:
        """What exploration maximises: the learned values, with every pair never tried
        in this exact state at ``q_init`` (optimism for untried pairs, as an unvisited
        table row has; off with ``[learn.network] untried_first = false``)."""
        values = self.action_values(obs)
        if self.config.network.untried_first:
            tried = self._tried.get(_key(obs))
            untried = np.ones(self._n_actions, dtype=bool) if tried is None else np.frombuffer(tried, dtype=np.uint8) == 0
            values = np.where(untried, self.config.q_init, values)
        return values

    def untried_mask(self, observations: np.ndarray) -> np.ndarray:
        """``(len(observations), n_actions)`` booleans: never tried in that state."""
        out = np.ones((len(observations), self._n_actions), dtype=bool)
        for i, row in enumerate(observations):
            tried = self._tried.get(_key(row))
            if tried is not None:
                out[i] = np.frombuffer(tried, dtype=np.uint8) == 0
        return out

    def note_tried(self, obs: Any, action: int) -> None:
        key = _key(obs)
        tried = self._tried.get(key)
        if tried is None:
            tried = self._tried[key] = bytearray(self._n_actions)
        tried[action] = 1

    def greedy(self, obs: Any) -> int:
        return self.greedy_action(obs)

    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        raise NotImplementedError

    # --- saving ------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The learned parameters (and whatever resuming keeps) as named arrays."""
        raise NotImplementedError

    @staticmethod
    def expected_arrays(n_features: int, n_actions: int, network: Any) -> dict[str, tuple[str, tuple[int, ...]]]:
        """Every array :meth:`to_arrays` writes, ``name -> (dtype, shape)``, from the
        architecture alone: a file's headers are checked against it before anything
        is read or built."""
        raise NotImplementedError

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        raise NotImplementedError


def _key(obs: Any) -> bytes:
    """An observation's bytes as float32: the feature vector is a function of the
    state, so equal bytes are the same state."""
    return np.asarray(obs, dtype=np.float32).tobytes()


def as_features(obs: Any, n_features: int) -> np.ndarray:
    """The observation as a float64 feature vector, refusing a table index with the
    reason (a tabular scene given to a function learner)."""
    x = np.asarray(obs, dtype=np.float64)
    if x.shape != (n_features,):
        raise TypeError(f"expected a feature vector of length {n_features}, got {obs!r}")
    return x
