"""What the function-approximation learners share: epsilon-greedy over computed values.

``linear-q`` and ``dqn`` see the feature observation (a float vector,
``[scene] observation = "features"``, see ``uarm_tui/sim/features.py``) and keep
no table: their values (:mod:`uarm_tui.learn.function_values`) are a function of
the features, so a state never visited still has values, and what is learnt in
one layout carries to states that look alike in another.

Exploration: epsilon-greedy with random ties, as the tables, plus *optimism for
untried pairs* (``[learn.network] untried_first``, on by default): exploration
and the learning targets value a pair never tried in its exact state at
``q_init``, as an unvisited table row does. A generalising function otherwise
carries the pessimism of thousands of -1 moves into every new state, and the one
move that leads to the grasp is never tried twice (measured: without it neither
learner succeeds once in 3,000 episodes of the default scene). Which pairs were
tried is kept in memory, keyed by the vector's bytes (the vector names its state
exactly, or with ``novelty = "egocentric"`` by what the gripper sees, see
:mod:`uarm_tui.learn.novelty`), and is not saved; the test policy reads the
learnt values alone.

A *guide* (``[learn.network] guide``, a share of the training episodes, 0 by
default): a Q-table over the same keys, learnt from every transition as the
egocentric table learns, plays that share of the episodes. It explores as
systematically as a table does, which a network whose values lag its
experience does not; the network learns from those episodes off-policy, and
from its own, which expose its own mistakes. (A guide that plays every episode
fails: the network's greedy choices are never tried, so nothing corrects them.)
"""

from __future__ import annotations

import math
import random
from typing import Any, Sequence

import numpy as np

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.learner import LearnerBase
from uarm_tui.learn.network_config import STATE
from uarm_tui.learn.novelty import novelty_key, state_key

TABULAR_HINT = "learners that accept it: linear-q, dqn"


class FunctionAgent(LearnerBase):
    """Epsilon-greedy over computed values, optimistic for untried pairs, with an optional guide table."""

    name = ""
    values_class: Any = None

    @classmethod
    def initial_values(cls, env: Any, config: LearnConfig, seed: int = 0) -> Any:
        raise NotImplementedError

    def __init__(self, values: Any, config: LearnConfig) -> None:
        if not isinstance(values, self.values_class):
            raise TypeError(f"the {self.name} learner keeps {self.values_class.__name__}, not {type(values).__name__}")
        super().__init__()  # update_hook: the tables' debug log; nothing calls it per pair here
        self.values = values
        self.config = config
        self.n_actions = values.n_actions
        # act() is a function of (values, epsilon, generator) only without the untried-first optimism and the guide
        self.choices_replayable = not config.network.untried_first and config.network.guide == 0
        self._key = novelty_key(config.network.novelty)
        self._ids: dict[bytes, int] = {}  # novelty key -> state id (see state_id)
        # the exact states learnt from, for the count (``len(values)``), when novelty keys are coarser
        self._learnt: set[bytes] | None = None if config.network.novelty == STATE else set()
        self._tried = np.zeros((0, self.n_actions), dtype=np.uint8)  # per state id: 1 where the pair was tried
        self._guide = np.zeros((0, self.n_actions)) if config.network.guide > 0 else None  # per state id (see guide)
        self._episodes = 0  # episodes begun (which ones the guide plays)
        self._guided = False  # does the guide choose this episode's actions?

    # --- the training loop's calls -----------------------------------------------------
    def begin_episode(self) -> None:
        """Nothing is deferred between episodes; with a guide, say whether it plays
        this one: evenly spread, ``guide`` of every episode (no generator drawn)."""
        share, n = self.config.network.guide, self._episodes
        self._guided = share > 0 and math.floor((n + 1) * share) > math.floor(n * share)
        self._episodes += 1

    @property
    def marks_tried(self) -> bool:
        """The untried-first optimism keeps which pairs were tried (actors share them)."""
        return self.config.network.untried_first

    def act(self, obs: Any, epsilon: float, rng: random.Random) -> tuple[int, bool]:
        """A random action with probability epsilon, else the best of
        :meth:`behaviour_values` (random ties); ``explored``: not the test policy's."""
        self.epsilon = epsilon
        self._rng = rng  # the episode's generator: dqn draws its minibatches from it
        if rng.random() < epsilon:
            return rng.randrange(self.n_actions), True
        values = self.values.action_values(obs)  # one forward pass serves both choices
        if self._guided:
            k = self.state_id(obs)  # first: it may grow the array
            action = self._best(self._guide[k], rng)
        else:
            action = self._best(self._optimistic(obs, values), rng)
        return action, action != int(np.argmax(values))  # the test policy: ties to the lowest

    def choose(self, values: Sequence[float], epsilon: float, rng: random.Random) -> tuple[int, bool]:
        """``act``'s choice where the values are ``values`` (what ``replay --verify``
        re-derives; exact only without the untried-first optimism)."""
        if rng.random() < epsilon:
            return rng.randrange(self.n_actions), True
        row = np.asarray(values, dtype=np.float64)
        action = self._best(row, rng)
        return action, action != int(np.argmax(row))

    @staticmethod
    def _best(row: np.ndarray, rng: random.Random) -> int:
        ties = np.flatnonzero(row == row.max())
        return int(ties[rng.randrange(len(ties))]) if len(ties) > 1 else int(ties[0])

    def behaviour_epsilon(self, epsilon: float) -> float:
        return epsilon

    def greedy(self, obs: Any) -> int:
        return self.values.greedy_action(obs)

    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        raise NotImplementedError

    # --- optimism for untried pairs ------------------------------------------------------
    def behaviour_values(self, obs: Any) -> np.ndarray:
        """The learnt values with every pair never tried in this exact state at ``q_init``."""
        return self._optimistic(obs, self.values.action_values(obs))

    def _optimistic(self, obs: Any, values: np.ndarray) -> np.ndarray:
        if not self.config.network.untried_first:
            return values
        k = self.state_id(obs)  # first: it may grow the array
        return np.where(self._tried[k] == 0, self.config.q_init, values)

    def state_id(self, obs: Any) -> int:
        """A small integer per distinct state, as ``[learn.network] novelty`` counts
        states (:mod:`uarm_tui.learn.novelty`): the row of the tried-pairs array,
        and what the replay buffer keeps per transition so a minibatch's masks are
        one array lookup."""
        return self._id_of_key(self._key(obs))

    def _id_of_key(self, key: bytes) -> int:
        k = self._ids.get(key)
        if k is None:
            k = self._ids[key] = len(self._ids)
            if k == len(self._tried):  # grow by half again: amortised, bounded by the states seen
                more = len(self._tried) // 2 + 16
                self._tried = np.concatenate([self._tried, np.zeros((more, self.n_actions), np.uint8)])
                if self._guide is not None:
                    self._guide = np.concatenate([self._guide, np.full((more, self.n_actions), self.config.q_init)])
        return k

    def tried_elsewhere(self, pairs: "Sequence[tuple[bytes, int]]") -> None:
        """Mark pairs another actor tried (``(observation bytes, action)``, see
        :func:`tried_key`), so that parallel actors do not each try every new pair."""
        for key, action in pairs:
            k = self._id_of_key(self._key(np.frombuffer(key, dtype=np.float32)))  # first: it may grow the array
            self._tried[k, action] = 1

    def untried_mask(self, ids: np.ndarray) -> np.ndarray:
        """``(len(ids), n_actions)`` booleans: never tried in the state of each id."""
        return self._tried[ids] == 0

    def note_transition(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        """Mark the pair tried and, with ``guide``, update the guide table: one
        Q-learning step over the novelty keys, as the egocentric table takes it."""
        k = self._mark_tried(obs, action)
        if self._guide is not None:
            nxt = self.state_id(next_obs)  # first: it may grow the array
            target = reward if terminated else reward + self.config.discount * float(self._guide[nxt].max())
            self._guide[k, action] += self.config.learn_rate * (target - self._guide[k, action])

    def note_tried(self, obs: Any, action: int) -> None:
        """Mark ``action`` tried in ``obs`` (an actor acting on its copy)."""
        self._mark_tried(obs, action)

    def _mark_tried(self, obs: Any, action: int) -> int:
        """Mark ``action`` tried in ``obs``; returns the state's id."""
        k = self.state_id(obs)
        if self._learnt is None:
            if not self._tried[k].any():
                self.values.learnt_from += 1
        else:
            exact = state_key(obs)
            if exact not in self._learnt:
                self._learnt.add(exact)
                self.values.learnt_from += 1
        self._tried[k, action] = 1
        return k


def tried_key(obs: Any) -> bytes:
    """What names an observation's state between processes (its float32 bytes;
    the receiver derives its novelty key from them)."""
    return state_key(obs)


def require_features(name: str, env: Any) -> None:
    """A function learner needs the feature observation: refuse anything else in one line."""
    if not env.scene.features:
        raise UarmError(
            f'--agent {name} learns from the feature observation: set [scene] observation = "features" '
            f"in the --config file (the tabular learners read the other views)"
        )


def n_states_of(env: Any) -> int:
    from uarm_tui.sim.factory import space_sizes

    return space_sizes(env.scene)[0]
