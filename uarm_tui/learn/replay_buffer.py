"""Experience replay for dqn: the last ``capacity`` transitions, drawn uniformly or by priority.

Minibatches are drawn by the generator the caller passes in (the episode's), so a seed repeats a run."""

from __future__ import annotations

import dataclasses
import random

import numpy as np

PRIORITY_FLOOR = 1e-3  # a transition with no TD error left is still drawn now and then
MAX_REPLAY_BYTES = 512 * 2**20  # refused before allocating (the settings' bound, 1,000,000 transitions, is 216 MB)


def _columns(n_features: int) -> dict[str, tuple[np.dtype, int]]:
    """Each array of a uniform buffer: dtype, values per transition."""
    return {
        "obs": (np.dtype(np.float32), n_features),
        "next_obs": (np.dtype(np.float32), n_features),
        "action": (np.dtype(np.int64), 1),
        "reward": (np.dtype(np.float32), 1),
        "done": (np.dtype(np.float32), 1),
        "next_id": (np.dtype(np.int64), 1),  # the next state's id (the learner's untried mask of it)
    }


PRIORITY_DTYPE = np.dtype(np.float64)


def transition_bytes(n_features: int, prioritized: bool) -> int:
    """Bytes one transition takes, from the arrays' dtypes (docs/learners.md quotes it)."""
    plain = sum(dtype.itemsize * width for dtype, width in _columns(n_features).values())
    return plain + (PRIORITY_DTYPE.itemsize if prioritized else 0)


@dataclasses.dataclass(frozen=True)
class Minibatch:
    """Drawn transitions (copies) and their importance weights (all 1 when uniform)."""

    indices: np.ndarray
    obs: np.ndarray
    next_obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    done: np.ndarray
    next_id: np.ndarray
    weights: np.ndarray


class ReplayBuffer:
    """Uniform replay: a ring of the last ``capacity`` transitions."""

    prioritized = False

    def __init__(self, capacity: int, n_features: int) -> None:
        if capacity < 1 or n_features < 1:
            raise ValueError(f"a replay buffer needs a capacity and features (got {capacity}, {n_features})")
        size = capacity * transition_bytes(n_features, self.prioritized)
        if size > MAX_REPLAY_BYTES:
            raise ValueError(f"a replay buffer of {capacity} transitions takes {size} bytes, more than {MAX_REPLAY_BYTES}")
        self.capacity = capacity
        self.n_features = n_features
        self._arrays = {name: np.zeros((capacity, width) if width > 1 else capacity, dtype=dtype)
                        for name, (dtype, width) in _columns(n_features).items()}
        self.stored = 0  # transitions ever added (the buffer holds the last ``capacity``)

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self._arrays.values())

    def __len__(self) -> int:
        return min(self.stored, self.capacity)

    def add(self, obs: np.ndarray, action: int, reward: float, next_obs: np.ndarray, done: bool, next_id: int) -> int:
        """Store one transition over the oldest; returns its slot."""
        i = self.stored % self.capacity
        a = self._arrays
        a["obs"][i] = obs
        a["next_obs"][i] = next_obs
        a["action"][i] = action
        a["reward"][i] = reward
        a["done"][i] = float(done)
        a["next_id"][i] = next_id
        self.stored += 1
        return i

    def sample(self, batch_size: int, rng: random.Random) -> Minibatch:
        """``batch_size`` slots drawn with replacement by ``rng``, uniformly."""
        held = len(self)
        idx = np.fromiter((rng.randrange(held) for _ in range(batch_size)), dtype=np.int64, count=batch_size)
        return self._batch(idx, np.ones(batch_size, dtype=np.float32))

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """Nothing to update: every transition is as likely as any other."""

    def _batch(self, idx: np.ndarray, weights: np.ndarray) -> Minibatch:
        a = self._arrays
        return Minibatch(idx, a["obs"][idx], a["next_obs"][idx], a["action"][idx], a["reward"][idx], a["done"][idx],
                         a["next_id"][idx], weights)


class PrioritizedReplayBuffer(ReplayBuffer):
    """Proportional prioritized replay (Schaul et al. 2016): slot ``i`` is drawn with
    probability ``p_i^alpha / sum_j p_j^alpha``, ``p_i = |TD error| + PRIORITY_FLOOR``,
    weighted by ``(held * P(i))^-beta`` over the batch's largest; a new transition
    gets the largest priority held (1 in an empty buffer), so it is drawn soon."""

    prioritized = True

    def __init__(self, capacity: int, n_features: int, alpha: float, beta: float) -> None:
        super().__init__(capacity, n_features)
        self.alpha, self.beta = alpha, beta
        self.priority = np.zeros(capacity, dtype=PRIORITY_DTYPE)

    @property
    def nbytes(self) -> int:
        return super().nbytes + self.priority.nbytes

    def add(self, obs: np.ndarray, action: int, reward: float, next_obs: np.ndarray, done: bool, next_id: int) -> int:
        held = len(self)  # before the add: a full ring's slot about to be overwritten still counts
        top = self.priority[:held].max(initial=1.0)
        i = super().add(obs, action, reward, next_obs, done, next_id)
        self.priority[i] = top
        return i

    def probabilities(self) -> np.ndarray:
        """Each held slot's probability of one draw (for tests and measurement)."""
        p = self.priority[: len(self)] ** self.alpha
        return p / p.sum()

    def sample(self, batch_size: int, rng: random.Random) -> Minibatch:
        held = len(self)
        p = self.priority[:held] ** self.alpha
        cumulative = np.cumsum(p)
        draws = np.fromiter((rng.random() for _ in range(batch_size)), dtype=np.float64, count=batch_size)
        idx = np.minimum(np.searchsorted(cumulative, draws * cumulative[-1], side="right"), held - 1)
        weights = (held * p[idx] / cumulative[-1]) ** -self.beta
        return self._batch(idx, (weights / weights.max()).astype(np.float32))

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """The drawn transitions' new priorities: ``|TD error| + PRIORITY_FLOOR``."""
        self.priority[indices] = np.abs(td_errors) + PRIORITY_FLOOR
