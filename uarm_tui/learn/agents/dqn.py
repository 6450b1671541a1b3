"""DQN (Mnih et al. 2015) with a Double-DQN target (van Hasselt et al. 2016), on PyTorch's CPU build.

One legible file in the shape of CleanRL's ``dqn.py``: an MLP over the feature
observation, an experience-replay buffer, a target network copied every
``target_update`` gradient steps, the Huber loss, Adam and gradient clipping.
Exploration is ``[learn]``'s epsilon schedule, as for every learner.

Determinism: the weights are initialised from a ``torch.Generator`` seeded by
the run seed (never torch's global generator), minibatches are drawn by the
episode's ``random.Random`` (seeded from (run seed, episode)), and PyTorch runs
on one thread with deterministic algorithms, so the same seed gives
byte-identical weights on the same machine.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uarm_tui.errors import UarmError
from uarm_tui.learn.agents.function_base import FunctionAgent, as_features
from uarm_tui.learn.network_config import MAX_PARAMETERS, NetworkConfig

PRIORITY_FLOOR = 1e-3  # a transition with no TD error left is still drawn now and then

INSTALL_HINT = "--agent dqn needs PyTorch: pip install 'uarm-tui[deep]' (torch==2.13.0, the CPU build)"


def require_torch() -> Any:
    """Import torch, or fail in one line saying how to install it."""
    try:
        import torch
    except ImportError:
        raise UarmError(INSTALL_HINT) from None
    torch.set_num_threads(1)  # one thread: determinism, and no oversubscription beside sweeps
    torch.use_deterministic_algorithms(True)
    return torch


class DQNAgent(FunctionAgent):
    """Q-learning with a network ``Q(x; theta)`` trained on replayed transitions:
    every ``train_every`` steps once the buffer holds ``learning_starts``, a
    minibatch ``(x, a, r, x', done)`` gives the target
    ``y = r + discount * (1 - done) * Q_target(x', argmax_a' Q(x'; theta))``
    (Double DQN; with ``double = false``, ``max_a' Q_target(x', a')``; pairs never
    tried in ``x'`` count at ``q_init`` in both, see ``behaviour_values``), and Adam
    takes one step on the Huber loss ``smooth_l1(Q(x, a; theta), y)``. With
    ``prioritized`` (the default) minibatches favour transitions with a large TD
    error, weighted back by importance sampling (Schaul et al. 2016): the one
    transition that shows the grasp is otherwise drowned by thousands of moves.
    A truncated step is not ``done``: it bootstraps, as for the tables."""

    name = "dqn"
    kind = "dqn"

    def __init__(self, n_features: int, n_actions: int, config, seed: int) -> None:
        super().__init__(n_features, n_actions, config, seed)
        net = config.network
        sizes = net.layer_sizes(self.n_features, self.n_actions)
        count = net.parameter_count(self.n_features, self.n_actions)
        if count > MAX_PARAMETERS:
            raise UarmError(f"learn.network: {count:,} parameters; at most {MAX_PARAMETERS:,} are supported")
        torch = self.torch = require_torch()
        generator = torch.Generator().manual_seed(self.seed)
        self.online = _mlp(torch, sizes, generator)
        self.target = _mlp(torch, sizes, None)
        self.target.load_state_dict(self.online.state_dict())
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=net.learn_rate)
        cap = net.replay_size
        self.buffer_obs = np.zeros((cap, self.n_features), dtype=np.float32)
        self.buffer_next = np.zeros((cap, self.n_features), dtype=np.float32)
        self.buffer_action = np.zeros(cap, dtype=np.int64)
        self.buffer_reward = np.zeros(cap, dtype=np.float32)
        self.buffer_done = np.zeros(cap, dtype=np.float32)
        self.priority = np.zeros(cap, dtype=np.float64)  # prioritized replay: |TD error| + PRIORITY_FLOOR
        self.stored = 0  # transitions ever stored (the buffer holds the last ``cap``)
        self.env_steps = 0
        self.gradient_steps = 0

    # --- values --------------------------------------------------------------------------
    def action_values(self, obs: Any) -> np.ndarray:
        x = self.torch.from_numpy(as_features(obs, self.n_features).astype(np.float32))
        with self.torch.no_grad():
            return self.online(x).double().numpy()

    # --- learning ------------------------------------------------------------------------
    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        self.note_tried(obs, action)
        net = self.config.network
        i = self.stored % net.replay_size
        self.buffer_obs[i] = as_features(obs, self.n_features)
        self.buffer_next[i] = as_features(next_obs, self.n_features)
        self.buffer_action[i] = action
        self.buffer_reward[i] = reward
        self.buffer_done[i] = float(terminated)
        self.priority[i] = self.priority[: min(self.stored, net.replay_size)].max(initial=1.0)  # new: sampled soon
        self.stored += 1
        self.env_steps += 1
        if self.stored >= max(net.learning_starts, 1) and self.env_steps % net.train_every == 0:
            self.train_step()

    def train_step(self) -> float:
        """One gradient step on a minibatch drawn by the episode's generator; the loss."""
        torch, net = self.torch, self.config.network
        held = min(self.stored, net.replay_size)
        idx, weights = self._sample(held)
        obs = torch.from_numpy(self.buffer_obs[idx])
        nxt = torch.from_numpy(self.buffer_next[idx])
        action = torch.from_numpy(self.buffer_action[idx])
        reward = torch.from_numpy(self.buffer_reward[idx])
        done = torch.from_numpy(self.buffer_done[idx])
        with torch.no_grad():
            online_next, target_next = self.online(nxt), self.target(nxt)
            if net.untried_first:  # optimism for untried pairs, as in behaviour_values
                untried = torch.from_numpy(self.untried_mask(self.buffer_next[idx]))
                online_next = online_next.masked_fill(untried, self.config.q_init)
                target_next = target_next.masked_fill(untried, self.config.q_init)
            if net.double:
                best = online_next.argmax(dim=1, keepdim=True)
                next_value = target_next.gather(1, best).squeeze(1)
            else:
                next_value = target_next.max(dim=1).values
            target = reward + self.config.discount * (1.0 - done) * next_value
        value = self.online(obs).gather(1, action.unsqueeze(1)).squeeze(1)
        losses = torch.nn.functional.smooth_l1_loss(value, target, reduction="none")
        loss = (losses * torch.from_numpy(weights)).mean()
        if net.prioritized:
            self.priority[idx] = np.abs((value - target).detach().double().numpy()) + PRIORITY_FLOOR
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.online.parameters(), net.max_grad_norm)
        self.optimizer.step()
        self.gradient_steps += 1
        if self.gradient_steps % net.target_update == 0:
            self.target.load_state_dict(self.online.state_dict())
        return float(loss.detach())

    def _sample(self, held: int) -> tuple[np.ndarray, np.ndarray]:
        """A minibatch's indices and importance weights, drawn by the episode's
        generator: uniform, or with ``prioritized`` proportional to priority^alpha
        (Schaul et al. 2016), weighted by ``(held * P(i))^-beta`` over its maximum."""
        net = self.config.network
        rng = self._rng
        if not net.prioritized:
            idx = np.fromiter((rng.randrange(held) for _ in range(net.batch_size)), dtype=np.int64, count=net.batch_size)
            return idx, np.ones(net.batch_size, dtype=np.float32)
        p = self.priority[:held] ** net.priority_alpha
        cumulative = np.cumsum(p)
        draws = np.fromiter((rng.random() for _ in range(net.batch_size)), dtype=np.float64, count=net.batch_size)
        idx = np.minimum(np.searchsorted(cumulative, draws * cumulative[-1], side="right"), held - 1)
        weights = (held * p[idx] / cumulative[-1]) ** -net.priority_beta
        return idx, (weights / weights.max()).astype(np.float32)

    # --- saving --------------------------------------------------------------------------
    def _layers(self) -> list[tuple[str, Any]]:
        return [(f"{prefix}.{name}", p) for prefix, module in (("online", self.online), ("target", self.target))
                for name, p in module.state_dict().items()]

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The online and target weights, Adam's moments and the step counters. The
        replay buffer is not saved (it would dwarf the weights), so a resumed run
        refills it: resuming keeps what was learned but is not bit-exact."""
        out = {name: t.detach().numpy().astype("<f4") for name, t in self._layers()}
        state = self.optimizer.state_dict()["state"]
        for k, p in enumerate(self.online.parameters()):
            moments = state.get(k)
            out[f"adam.{k}.exp_avg"] = (moments["exp_avg"] if moments else self.torch.zeros_like(p)).numpy().astype("<f4")
            out[f"adam.{k}.exp_avg_sq"] = (moments["exp_avg_sq"] if moments else self.torch.zeros_like(p)).numpy().astype("<f4")
        adam_steps = int(state[0]["step"]) if 0 in state else 0
        out["counters"] = np.array([self.stored, self.env_steps, self.gradient_steps, adam_steps], dtype="<i8")
        return out

    @staticmethod
    def expected_arrays(n_features: int, n_actions: int, network: NetworkConfig) -> dict[str, tuple[str, tuple[int, ...]]]:
        """Every array :meth:`to_arrays` writes, from the architecture alone (a file's
        headers are checked against this before anything is read or built)."""
        params = parameter_shapes(network.layer_sizes(n_features, n_actions))
        out = {f"{prefix}.{name}": ("<f4", shape) for prefix in ("online", "target") for name, shape in params}
        for k, (_, shape) in enumerate(params):
            out[f"adam.{k}.exp_avg"] = ("<f4", shape)
            out[f"adam.{k}.exp_avg_sq"] = ("<f4", shape)
        out["counters"] = ("<i8", (4,))
        return out

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        torch = self.torch
        for prefix, module in (("online", self.online), ("target", self.target)):
            module.load_state_dict({n: torch.from_numpy(np.array(arrays[f"{prefix}.{n}"], dtype=np.float32))
                                    for n in module.state_dict()})
        stored, env_steps, gradient_steps, adam_steps = (int(v) for v in arrays["counters"])
        self.stored, self.env_steps, self.gradient_steps = 0, env_steps, gradient_steps  # the buffer starts empty
        if adam_steps:
            state = {k: {"step": torch.tensor(float(adam_steps)),
                         "exp_avg": torch.from_numpy(np.array(arrays[f"adam.{k}.exp_avg"], dtype=np.float32)),
                         "exp_avg_sq": torch.from_numpy(np.array(arrays[f"adam.{k}.exp_avg_sq"], dtype=np.float32))}
                     for k, _ in enumerate(self.online.parameters())}
            saved = self.optimizer.state_dict()
            saved["state"] = state
            self.optimizer.load_state_dict(saved)


def parameter_shapes(sizes: tuple[int, ...]) -> list[tuple[str, tuple[int, ...]]]:
    """The MLP's parameters in ``state_dict`` order: ``2k.weight``, ``2k.bias`` for
    the k-th linear layer (the ReLUs between them have none)."""
    out: list[tuple[str, tuple[int, ...]]] = []
    for k, (fan_in, fan_out) in enumerate(zip(sizes, sizes[1:])):
        out += [(f"{2 * k}.weight", (fan_out, fan_in)), (f"{2 * k}.bias", (fan_out,))]
    return out


def _mlp(torch: Any, sizes: tuple[int, ...], generator: Any) -> Any:
    """Linear layers with ReLU between them. With a generator, PyTorch's default
    initialisation (uniform in +-1/sqrt(fan_in), weights and biases) drawn from
    it; without one, zeros (a target network, overwritten at once)."""
    layers: list[Any] = []
    for k, (fan_in, fan_out) in enumerate(zip(sizes, sizes[1:])):
        layer = torch.nn.utils.skip_init(torch.nn.Linear, fan_in, fan_out)
        with torch.no_grad():
            if generator is None:
                layer.weight.zero_()
                layer.bias.zero_()
            else:
                bound = 1.0 / fan_in**0.5
                layer.weight.copy_(torch.rand((fan_out, fan_in), generator=generator) * 2 * bound - bound)
                layer.bias.copy_(torch.rand((fan_out,), generator=generator) * 2 * bound - bound)
        layers.append(layer)
        if k < len(sizes) - 2:
            layers.append(torch.nn.ReLU())
    return torch.nn.Sequential(*layers)
