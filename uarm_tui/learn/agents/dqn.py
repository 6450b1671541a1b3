"""DQN (Mnih et al. 2015) with a Double-DQN target (van Hasselt et al. 2016), on PyTorch's CPU build.

In the shape of CleanRL's ``dqn.py``: an MLP over the feature observation, an
experience-replay buffer, a target network copied every ``target_update``
gradient steps, the Huber loss, Adam and gradient clipping, and prioritized
replay (Schaul et al. 2016). Exploration is ``[learn]``'s epsilon schedule, as
for every learner, with the optimism for untried pairs of ``function_base``.

Determinism: the weights are initialised from a ``torch.Generator`` seeded by
the run seed (never torch's global generator), minibatches are drawn by the
episode's ``random.Random`` (seeded from (run seed, episode)), and PyTorch runs
on one thread with deterministic algorithms, so the same seed gives
byte-identical weights on the same machine.

Memory: the buffer holds ``replay_size`` transitions of two float32 feature
vectors (23 floats each) and a few scalars: 205 bytes a transition, 4.1 MB at
the default 20,000 (at most 205 MB at the bound of 1,000,000).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uarm_tui.learn.agents.function_base import FunctionAgent, n_states_of, require_features
from uarm_tui.learn.function_values import N_FEATURES, NetworkValues, as_features

PRIORITY_FLOOR = 1e-3  # a transition with no TD error left is still drawn now and then


class DQNAgent(FunctionAgent):
    """Q-learning with a network ``Q(x; theta)`` trained on replayed transitions:
    every ``train_every`` steps once the buffer holds ``learning_starts``, a
    minibatch ``(x, a, r, x', done)`` gives the target
    ``y = r + discount * (1 - done) * Q_target(x', argmax_a' Q(x'; theta))``
    (Double DQN; with ``double = false``, ``max_a' Q_target(x', a')``; pairs never
    tried in ``x'`` count at ``q_init`` in both), and Adam takes one step on the
    Huber loss ``smooth_l1(Q(x, a; theta), y)``, each transition weighted back by
    importance sampling when the draw is prioritized. A truncated step is not
    ``done``: it bootstraps, as for the tables.

    The buffer is not saved: a resumed run keeps the weights, the target network,
    Adam's moments and the step counters, and refills the buffer, so it continues
    what was learnt but is not bit-identical to an uninterrupted run; nor are the
    tried pairs, so it explores by epsilon alone (``run_state.without_lost_memory``)."""

    name = "dqn"
    values_class = NetworkValues

    @classmethod
    def initial_values(cls, env: Any, config, seed: int = 0) -> NetworkValues:
        require_features(cls.name, env)
        return NetworkValues(n_states_of(env), int(env.action_space.n), config.network, seed)

    def __init__(self, values: NetworkValues, config) -> None:
        super().__init__(values, config)
        wanted = config.network.layer_sizes(N_FEATURES, self.n_actions)
        if tuple(values.layers) != tuple(wanted):
            from uarm_tui.errors import UarmError

            raise UarmError(
                f"the network's layers are {list(values.layers)}, [learn.network] asks for {list(wanted)}: "
                "resume it with the settings it was trained with"
            )
        self.torch = values.torch
        cap = config.network.replay_size
        self.buffer_obs = np.zeros((cap, N_FEATURES), dtype=np.float32)
        self.buffer_next = np.zeros((cap, N_FEATURES), dtype=np.float32)
        self.buffer_action = np.zeros(cap, dtype=np.int64)
        self.buffer_reward = np.zeros(cap, dtype=np.float32)
        self.buffer_done = np.zeros(cap, dtype=np.float32)
        self.buffer_next_id = np.zeros(cap, dtype=np.int64)  # the next state's id, for its untried mask
        self.priority = np.zeros(cap, dtype=np.float64)  # |TD error| + PRIORITY_FLOOR
        self.stored = 0  # transitions stored (the buffer holds the last ``cap``)

    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        self.note_transition(obs, action, reward, next_obs, terminated)
        net = self.config.network
        i = self.stored % net.replay_size
        held = min(self.stored, net.replay_size)
        self.buffer_obs[i] = as_features(obs, N_FEATURES)
        self.buffer_next[i] = as_features(next_obs, N_FEATURES)
        self.buffer_action[i] = action
        self.buffer_reward[i] = reward
        self.buffer_done[i] = float(terminated)
        self.buffer_next_id[i] = self.state_id(next_obs)
        self.priority[i] = self.priority[:held].max(initial=1.0)  # new: drawn soon
        self.stored += 1
        self.values.env_steps += 1
        if self.stored >= max(net.learning_starts, 1) and self.values.env_steps % net.train_every == 0:
            self.train_step()

    def train_step(self) -> float:
        """One gradient step on a minibatch drawn by the episode's generator; the loss."""
        torch, net, v = self.torch, self.config.network, self.values
        idx, weights = self._sample(min(self.stored, net.replay_size))
        obs = torch.from_numpy(self.buffer_obs[idx])
        nxt = torch.from_numpy(self.buffer_next[idx])
        action = torch.from_numpy(self.buffer_action[idx])
        reward = torch.from_numpy(self.buffer_reward[idx])
        done = torch.from_numpy(self.buffer_done[idx])
        with torch.no_grad():
            online_next, target_next = v.online(nxt), v.target(nxt)
            if net.untried_first:
                untried = torch.from_numpy(self.untried_mask(self.buffer_next_id[idx]))
                online_next = online_next.masked_fill(untried, self.config.q_init)
                target_next = target_next.masked_fill(untried, self.config.q_init)
            if net.double:
                next_value = target_next.gather(1, online_next.argmax(dim=1, keepdim=True)).squeeze(1)
            else:
                next_value = target_next.max(dim=1).values
            target = reward + self.config.discount * (1.0 - done) * next_value
        value = v.online(obs).gather(1, action.unsqueeze(1)).squeeze(1)
        losses = torch.nn.functional.smooth_l1_loss(value, target, reduction="none")
        loss = (losses * torch.from_numpy(weights)).mean()
        if net.prioritized:
            self.priority[idx] = np.abs((value - target).detach().double().numpy()) + PRIORITY_FLOOR
        v.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(v.online.parameters(), net.max_grad_norm)
        v.optimizer.step()
        v.gradient_steps += 1
        if v.gradient_steps % net.target_update == 0:
            v.target.load_state_dict(v.online.state_dict())
        return float(loss.detach())

    def _sample(self, held: int) -> tuple[np.ndarray, np.ndarray]:
        """A minibatch's indices and importance weights, drawn by the episode's
        generator: uniform, or with ``prioritized`` in proportion to
        priority^alpha, weighted by ``(held * P(i))^-beta`` over its maximum."""
        net, rng = self.config.network, self._rng
        if not net.prioritized:
            idx = np.fromiter((rng.randrange(held) for _ in range(net.batch_size)), dtype=np.int64, count=net.batch_size)
            return idx, np.ones(net.batch_size, dtype=np.float32)
        p = self.priority[:held] ** net.priority_alpha
        cumulative = np.cumsum(p)
        draws = np.fromiter((rng.random() for _ in range(net.batch_size)), dtype=np.float64, count=net.batch_size)
        idx = np.minimum(np.searchsorted(cumulative, draws * cumulative[-1], side="right"), held - 1)
        weights = (held * p[idx] / cumulative[-1]) ** -net.priority_beta
        return idx, (weights / weights.max()).astype(np.float32)
