"""Semi-gradient Q-learning with a linear value over the feature observation (numpy only)."""

from __future__ import annotations

from typing import Any

import numpy as np

from uarm_tui.learn.agents.function_base import FunctionAgent, n_states_of, require_features
from uarm_tui.learn.function_values import N_FEATURES, LinearValues, as_features


class LinearQAgent(FunctionAgent):
    """``Q(s, a) = W[a] . x(s) + b[a]`` over the features ``x``, learnt by
    semi-gradient Q-learning with a normalised step:
    ``delta = r + discount * max_a' Q(s', a') - Q(s, a)`` (``r`` alone when terminal;
    pairs never tried count at ``q_init``, see ``behaviour_values``),
    ``W[a] += rate * delta * x / (|x|^2 + 1)``, ``b[a] += rate * delta / (|x|^2 + 1)``
    (``rate`` is ``[learn.network] linear_rate``; the normalisation keeps a step
    from overshooting, whatever the features' scale).

    It is the baseline that shows what a network adds: a value linear in these
    features cannot express a conjunction such as "the object is under the
    gripper" (``object_dx == 0 and object_dy == 0``), which makes "go down" right
    in one state and wrong beside it (docs/learners.md: where that leaves it).
    """

    name = "linear-q"
    values_class = LinearValues

    @classmethod
    def initial_values(cls, env: Any, config, seed: int = 0) -> LinearValues:
        require_features(cls.name, env, config)
        return LinearValues(n_states_of(env), int(env.action_space.n), config.q_init)

    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        self.note_transition(obs, action, reward, next_obs, terminated)
        v = self.values
        x = as_features(obs, N_FEATURES)
        target = float(reward)
        if not terminated:
            target += self.config.discount * float(np.max(self.behaviour_values(next_obs)))
        delta = target - float(v.weights[action] @ x + v.bias[action])
        step = self.config.network.linear_rate * delta / (float(x @ x) + 1.0)
        v.weights[action] += step * x
        v.bias[action] += step
