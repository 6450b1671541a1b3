"""DQN (Mnih et al. 2015) with a Double-DQN target (van Hasselt et al. 2016), on PyTorch's CPU build.

In CleanRL's shape; determinism, memory (208 bytes a transition, 216 prioritized): docs/architecture.md, "Module notes"."""

from __future__ import annotations

from typing import Any


from uarm_tui.learn.agents.function_base import FunctionAgent, n_states_of, require_features
from uarm_tui.learn.n_step import NStepReturns, NStepTransition
from uarm_tui.learn.function_values import N_FEATURES, NetworkValues, as_features
from uarm_tui.learn.replay_buffer import PrioritizedReplayBuffer, ReplayBuffer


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
        require_features(cls.name, env, config)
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
        net = config.network
        multi = net.n_step > 1  # only then does the buffer keep each transition's discount ** steps
        self.buffer: ReplayBuffer = (
            PrioritizedReplayBuffer(net.replay_size, N_FEATURES, net.priority_alpha, net.priority_beta, multi)
            if net.prioritized else ReplayBuffer(net.replay_size, N_FEATURES, multi)
        )
        self._n_step = NStepReturns(net.n_step, config.discount)  # n = 1: each step stored as it comes
        self._last_next: Any = None  # the last step's arrival: a truncated episode's rest bootstraps there
        self._began_at = values.env_steps  # the environment step the episode began on (the opening reads it)

    def begin_episode(self) -> None:
        """With n-step returns, a truncated episode's last transitions are stored now;
        the episode's opening is fixed at the step it begins on."""
        if self._n_step.pending:
            self._store(self._n_step.end_episode(self._last_next))
        self._began_at = self.values.env_steps
        super().begin_episode()

    def behaviour_epsilon(self, epsilon: float) -> float:
        """The schedule's epsilon, raised by ``[learn.network]``'s opening while it lasts."""
        return self.config.network.opened(epsilon, self._began_at)

    def act(self, obs: Any, epsilon: float, rng: Any) -> tuple[int, bool]:
        """With n-step returns, an action other than the test policy's ends the pending
        returns here (Watkins's cut): they bootstrap from this state, so what exploring
        costs later is never charged to the greedy actions before it."""
        action, explored = super().act(obs, self.behaviour_epsilon(epsilon), rng)
        if explored and self._n_step.pending:
            self._store(self._n_step.end_episode(self._last_next))
        return action, explored

    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        self.note_transition(obs, action, reward, next_obs, terminated)
        net = self.config.network
        arrival = (as_features(next_obs, N_FEATURES), self.state_id(next_obs))
        self._last_next = arrival
        self._store(self._n_step.add(as_features(obs, N_FEATURES), action, reward, arrival, terminated))
        self.values.env_steps += 1
        if self.buffer.stored >= max(net.learning_starts, 1) and self.values.env_steps % net.train_every == 0:
            self.train_step()

    def _store(self, transitions: "list[NStepTransition]") -> None:
        gamma = self.config.discount
        for t in transitions:
            x_next, next_id = t.next_obs
            self.buffer.add(t.obs, t.action, t.reward, x_next, t.terminated, next_id, gamma**t.steps)

    def train_step(self) -> float:
        """One gradient step on a minibatch drawn by the episode's generator; the loss."""
        torch, net, v = self.torch, self.config.network, self.values
        batch = self.buffer.sample(net.batch_size, self._rng)
        obs = torch.from_numpy(batch.obs)
        nxt = torch.from_numpy(batch.next_obs)
        action = torch.from_numpy(batch.action)
        reward = torch.from_numpy(batch.reward)
        done = torch.from_numpy(batch.done)
        with torch.no_grad():
            online_next, target_next = v.online(nxt), v.target(nxt)
            if net.untried_first:
                untried = torch.from_numpy(self.untried_mask(batch.next_id))
                online_next = online_next.masked_fill(untried, self.config.q_init)
                target_next = target_next.masked_fill(untried, self.config.q_init)
            if self.blocked is not None:  # skip_blocked: the max runs over the moves that can be made
                blocked = torch.from_numpy(self.blocked(batch.next_obs))
                online_next = online_next.masked_fill(blocked, -torch.inf)
                target_next = target_next.masked_fill(blocked, -torch.inf)
            if net.double:
                next_value = target_next.gather(1, online_next.argmax(dim=1, keepdim=True)).squeeze(1)
            else:
                next_value = target_next.max(dim=1).values
            bootstrap = self.config.discount if batch.bootstrap is None else torch.from_numpy(batch.bootstrap)
            target = reward + bootstrap * (1.0 - done) * next_value
        value = v.online(obs).gather(1, action.unsqueeze(1)).squeeze(1)
        losses = torch.nn.functional.smooth_l1_loss(value, target, reduction="none")
        loss = (losses * torch.from_numpy(batch.weights)).mean()
        if net.prioritized:
            self.buffer.update_priorities(batch.indices, (value - target).detach().double().numpy())
        v.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(v.online.parameters(), net.max_grad_norm)
        v.optimizer.step()
        v.gradient_steps += 1
        if v.gradient_steps % net.target_update == 0:
            v.target.load_state_dict(v.online.state_dict())
        return float(loss.detach())
