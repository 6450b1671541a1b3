"""Semi-gradient Q-learning with a linear value over the feature observation (numpy only)."""

from __future__ import annotations

from typing import Any

import numpy as np

from uarm_tui.learn.agents.function_base import FunctionAgent, as_features
from uarm_tui.learn.network_config import NetworkConfig


class LinearQAgent(FunctionAgent):
    """``Q(s, a) = W[a] . x(s) + b[a]`` over the features ``x``, learnt by
    semi-gradient Q-learning with a normalised step:
    ``delta = r + discount * max_a' Q(s', a') - Q(s, a)`` (``r`` alone when terminal;
    pairs never tried count at ``q_init``, see :meth:`behaviour_values`),
    ``W[a] += rate * delta * x / (|x|^2 + 1)``, ``b[a] += rate * delta / (|x|^2 + 1)``
    (``rate`` is ``[learn.network] linear_rate``; the normalisation keeps a step
    below the one that would overshoot, whatever the features' scale).

    It is the baseline that shows what a network adds: a value linear in these
    features cannot express a conjunction such as "the object is under the
    gripper" (``object_dx == 0 and object_dy == 0``), which is what makes
    "go down" right in one state and wrong beside it; docs/learners.md shows where
    that leaves it.
    """

    name = "linear-q"
    kind = "linear"

    def __init__(self, n_features: int, n_actions: int, config, seed: int) -> None:
        super().__init__(n_features, n_actions, config, seed)
        self.weights = np.zeros((self.n_actions, self.n_features), dtype=np.float64)
        self.bias = np.full(self.n_actions, float(config.q_init), dtype=np.float64)
        self.updates = 0

    def action_values(self, obs: Any) -> np.ndarray:
        return self.weights @ as_features(obs, self.n_features) + self.bias

    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        self.note_tried(obs, action)
        x = as_features(obs, self.n_features)
        target = float(reward)
        if not terminated:
            target += self.config.discount * float(np.max(self.behaviour_values(next_obs)))
        delta = target - float(self.weights[action] @ x + self.bias[action])
        step = self.config.network.linear_rate * delta / (float(x @ x) + 1.0)
        self.weights[action] += step * x
        self.bias[action] += step
        self.updates += 1

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"weights": self.weights.copy(), "bias": self.bias.copy(), "updates": np.array([self.updates], dtype=np.int64)}

    @staticmethod
    def expected_arrays(n_features: int, n_actions: int, network: NetworkConfig) -> dict[str, tuple[str, tuple[int, ...]]]:
        return {"weights": ("<f8", (n_actions, n_features)), "bias": ("<f8", (n_actions,)), "updates": ("<i8", (1,))}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.weights = np.array(arrays["weights"], dtype=np.float64)
        self.bias = np.array(arrays["bias"], dtype=np.float64)
        self.updates = int(arrays["updates"][0])
