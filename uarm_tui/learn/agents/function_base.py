"""What the function-approximation learners share: epsilon-greedy over computed values.

With the optimism for untried pairs (learn/tried_pairs.py) and a guide table; why: docs/architecture.md, "Module notes"."""

from __future__ import annotations

import math
import random
from typing import Any, Sequence

import numpy as np

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.learner import LearnerBase
from uarm_tui.learn.network_config import STATE
from uarm_tui.learn.novelty import novelty_key
from uarm_tui.learn.tried_pairs import TriedPairs, tried_key

__all__ = ["FunctionAgent", "n_states_of", "require_features", "tried_key"]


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
        # (and without skip_blocked, whose choices read the env's blocked moves)
        self.choices_replayable = not config.network.untried_first and config.network.guide == 0 and not config.network.skip_blocked
        # the states learnt from are counted exactly (``len(values)``), whatever the novelty keys
        self.tried = TriedPairs(self.n_actions, novelty_key(config.network.novelty, None), config.network.novelty != STATE)
        self._guide = np.zeros((0, self.n_actions)) if config.network.guide > 0 else None  # per state id (see guide)
        self._episodes = 0  # episodes begun (which ones the guide plays)
        self._guided = False  # does the guide choose this episode's actions?

    def attach_env(self, env: Any) -> None:
        """The novelty keys read what the gripper sees in ``env`` (before anything is tried)."""
        novelty = self.config.network.novelty
        # exact states are counted by their bytes where they repeat; a continuous scene's never do
        # (that set would grow by every state met): there the count is of the novelty keys first tried
        exact = novelty != STATE and not env.scene.continuous
        self.tried = TriedPairs(self.n_actions, novelty_key(novelty, env), exact)
        if self.config.network.skip_blocked:
            self.values.blocked = env.blocked_actions  # the greedy policy, wherever it is read, skips them too

    @property
    def blocked(self) -> Any:
        """``[learn.network] skip_blocked``: the env's ``blocked_actions`` (None: nothing is skipped)."""
        return self.values.blocked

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
        blocked = None if self.blocked is None else self.blocked(obs)
        if rng.random() < epsilon:
            if blocked is None:
                return rng.randrange(self.n_actions), True
            allowed = np.flatnonzero(~blocked)
            return int(allowed[rng.randrange(len(allowed))]), True
        values = self.values.action_values(obs)  # one forward pass serves both choices
        row = self._guide_row(self.state_id(obs)) if self._guided else self._optimistic(obs, values)
        if blocked is not None:
            row, values = np.where(blocked, -np.inf, row), np.where(blocked, -np.inf, values)
        action = self._best(row, rng)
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
        """The learnt values with every pair never tried in this exact state at ``q_init``
        (and, with ``skip_blocked``, every blocked move at minus infinity)."""
        values = self._optimistic(obs, self.values.action_values(obs))
        return values if self.blocked is None else np.where(self.blocked(obs), -np.inf, values)

    def _optimistic(self, obs: Any, values: np.ndarray) -> np.ndarray:
        if not self.config.network.untried_first:
            return values
        return np.where(self.tried.untried(self.state_id(obs)), self.config.q_init, values)

    def state_id(self, obs: Any) -> int:
        """A small integer per distinct state, as ``[learn.network] novelty`` counts states."""
        return self.tried.state_id(obs)

    def tried_elsewhere(self, pairs: "Sequence[tuple[bytes, int]]") -> None:
        """Mark pairs another actor tried (``(tried_key(obs), action)``), so that
        parallel actors do not each try every new pair."""
        self.tried.mark_elsewhere(pairs)

    def untried_mask(self, ids: np.ndarray) -> np.ndarray:
        """``(len(ids), n_actions)`` booleans: never tried in the state of each id."""
        return self.tried.untried_mask(ids)

    def _guide_row(self, k: int) -> np.ndarray:
        """The guide's row of state id ``k`` (rows grow with the ids, new ones at ``q_init``)."""
        assert self._guide is not None
        if k >= len(self._guide):
            more = self.tried.capacity - len(self._guide)
            self._guide = np.concatenate([self._guide, np.full((more, self.n_actions), self.config.q_init)])
        return self._guide[k]

    def note_transition(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        """Mark the pair tried and, with ``guide``, update the guide table: one
        Q-learning step over the novelty keys, as the egocentric table takes it."""
        k = self._mark_tried(obs, action)
        if self._guide is not None:
            nxt = self.state_id(next_obs)
            ahead = self._guide_row(nxt)
            if self.blocked is not None and not terminated:  # skip_blocked: the best move that can be made
                ahead = np.where(self.blocked(next_obs), -np.inf, ahead)
            target = reward if terminated else reward + self.config.discount * float(ahead.max())
            row = self._guide_row(k)
            row[action] += self.config.learn_rate * (target - row[action])

    def note_tried(self, obs: Any, action: int) -> None:
        """Mark ``action`` tried in ``obs`` (an actor acting on its copy)."""
        self._mark_tried(obs, action)

    def _mark_tried(self, obs: Any, action: int) -> int:
        """Mark ``action`` tried in ``obs``; returns the state's id."""
        k, first = self.tried.mark(obs, action)
        if first:
            self.values.learnt_from += 1
        return k


def require_features(name: str, env: Any, config: Any = None) -> None:
    """A function learner needs the feature observation: refuse anything else in one
    line; and on a continuous scene, optimism keyed on exact states (none repeats
    across episodes, so every pair would stay untried and the memory grow per state)."""
    if not env.scene.features:
        raise UarmError(
            f'--agent {name} learns from the feature observation: set [scene] observation = "features" '
            f"in the --config file (the tabular learners read the other views)"
        )
    net = getattr(config, "network", None)
    if net is not None and env.scene.continuous and net.untried_first and net.novelty == STATE:
        raise UarmError(
            f'--agent {name}: [learn.network] novelty = "state" on a scene with uniform layouts, where no exact '
            'state repeats between episodes: use novelty = "egocentric" (or untried_first = false)'
        )


def n_states_of(env: Any) -> int:
    from uarm_tui.sim.factory import space_sizes

    return space_sizes(env.scene)[0]
