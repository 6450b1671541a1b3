"""The function learners, linear-q and dqn: each update rule against a step computed
by hand (numpy, independent of the learner's code), determinism, and the
missing-torch message."""

from __future__ import annotations

import random
import subprocess
import sys

import numpy as np
import pytest

from uarm_tui.learn.agents.dqn import DQNAgent
from uarm_tui.learn.agents.linear_q import LinearQAgent
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.function_values import N_FEATURES, LinearValues, NetworkValues, parameter_shapes
from uarm_tui.learn.network_config import NetworkConfig

torch = pytest.importorskip("torch")


def linear(config: LearnConfig, n_actions: int) -> LinearQAgent:
    return LinearQAgent(LinearValues(100, n_actions, config.q_init), config)


def dqn(config: LearnConfig, n_actions: int, seed: int) -> DQNAgent:
    return DQNAgent(NetworkValues(100, n_actions, config.network, seed), config)


def vec(*head: float) -> np.ndarray:
    """A feature vector: ``head`` then zeros."""
    out = np.zeros(N_FEATURES, dtype=np.float32)
    out[: len(head)] = head
    return out


def test_linear_q_step_is_the_normalised_semi_gradient_by_hand():
    cfg = LearnConfig(discount=0.8, network=NetworkConfig(linear_rate=0.5, untried_first=False))
    agent = linear(cfg, 2)
    v = agent.values
    v.weights[:, :3] = [[0.1, -0.2, 0.3], [0.5, 0.0, -0.5]]
    v.bias[:] = [0.05, -0.05]
    x, x2 = vec(1.0, 0.5, -1.0), vec(0.0, 1.0, 0.5)
    q = lambda w, b, u: w @ u.astype(np.float64) + b  # noqa: E731
    w, b = v.weights.copy(), v.bias.copy()
    target = -1.0 + 0.8 * max(q(w, b, x2))
    delta = target - q(w, b, x)[1]
    step = 0.5 * delta / (float(x.astype(np.float64) @ x) + 1.0)
    agent.learn(x, 1, -1.0, x2, terminated=False)
    np.testing.assert_allclose(v.weights[1], w[1] + step * x, rtol=1e-12)
    np.testing.assert_allclose(v.bias[1], b[1] + step, rtol=1e-12)
    np.testing.assert_array_equal(v.weights[0], w[0])  # only the action taken moves
    agent.learn(x, 0, 10.0, x2, terminated=True)  # terminal: the reward alone
    delta0 = 10.0 - q(w, b, x)[0]
    np.testing.assert_allclose(v.bias[0], b[0] + 0.5 * delta0 / (float(x.astype(np.float64) @ x) + 1.0))


def test_untried_pairs_are_valued_at_q_init_for_exploration_only():
    cfg = LearnConfig(q_init=0.0)
    agent = linear(cfg, 3)
    agent.values.bias[:] = [-1.0, -2.0, -3.0]
    x = vec()
    assert agent.greedy(x) == 0  # the test policy reads the learned values
    np.testing.assert_array_equal(agent.behaviour_values(x), [0.0, 0.0, 0.0])
    agent.note_tried(x, 1)
    np.testing.assert_array_equal(agent.behaviour_values(x), [0.0, -2.0, 0.0])


def forward(p, x):
    """The MLP by hand: its outputs and each layer's input."""
    h = x
    acts = [h]
    for k in range(0, len(p) - 2, 2):
        h = np.maximum(p[k] @ h.T + p[k + 1][:, None], 0).T
        acts.append(h)
    return (p[-2] @ h.T + p[-1][:, None]).T, acts


def numpy_targets(params, target_params, batch, discount, double, blocked=None):
    """The (Double-)DQN targets by hand; ``blocked`` (a function of the next
    observations, as ``skip_blocked``'s) leaves moves out of the max."""
    _, _, reward, nxt, done = batch
    q_next_online, _ = forward(params, nxt)
    q_next_target, _ = forward(target_params, nxt)
    if blocked is not None:
        mask = blocked(nxt.astype(np.float32))
        q_next_online, q_next_target = np.where(mask, -np.inf, q_next_online), np.where(mask, -np.inf, q_next_target)
    best = q_next_online.argmax(1) if double else q_next_target.argmax(1)
    return reward + discount * (1 - done) * q_next_target[np.arange(len(best)), best]


def numpy_dqn_step(params, target_params, batch, discount, lr, double):
    """One DQN step by hand: forward, Double-DQN target, Huber gradient, backprop,
    gradient clipping (not reached here) and Adam's first step."""
    obs, action, _, _, _ = batch
    y = numpy_targets(params, target_params, batch, discount, double)
    q, acts = forward(params, obs)
    diff = q[np.arange(len(action)), action] - y
    dloss = np.where(np.abs(diff) < 1, diff, np.sign(diff)) / len(diff)  # smooth_l1, mean
    grad_out = np.zeros_like(q)
    grad_out[np.arange(len(action)), action] = dloss
    grads = [None] * len(params)
    g = grad_out
    for k in range(len(params) - 2, -1, -2):
        grads[k] = g.T @ acts[k // 2]
        grads[k + 1] = g.sum(0)
        if k:
            g = (g @ params[k]) * (acts[k // 2] > 0)
    eps = 1e-8  # Adam's first step: m_hat = g, v_hat = g^2
    return [p - lr * gr / (np.sqrt(gr * gr) + eps) for p, gr in zip(params, grads)]


@pytest.mark.parametrize("double", [True, False])
def test_dqn_step_is_the_double_dqn_huber_adam_step_by_hand(double):
    net = NetworkConfig(hidden_units=4, hidden_layers=1, batch_size=3, learning_starts=3, target_update=1000,
                        learn_rate=0.01, double=double, untried_first=False, prioritized=False)
    agent = dqn(LearnConfig(discount=0.8, network=net), 4, seed=7)
    gen = np.random.default_rng(1)
    with torch.no_grad():  # a target that ranks the actions in reverse, so the two targets differ
        agent.values.target.load_state_dict(agent.values.online.state_dict())
        last = list(agent.values.target.parameters())[-2:]
        for p in last:
            p.mul_(-1.0)
    params = [p.detach().numpy().astype(np.float64).copy() for p in agent.values.online.parameters()]
    target_params = [p.detach().numpy().astype(np.float64).copy() for p in agent.values.target.parameters()]
    steps = [(gen.normal(size=N_FEATURES), a, r, gen.normal(size=N_FEATURES), d) for a, r, d in ((0, -1.0, 0.0), (3, 5.0, 0.0), (1, 10.0, 1.0))]
    draw = random.Random(3)  # the generator the minibatch is drawn from, replayed
    for x, a, r, x2, d in steps[:2]:
        agent.learn(x.astype(np.float32), a, r, x2.astype(np.float32), bool(d))
    agent._rng = random.Random(3)
    x, a, r, x2, d = steps[2]
    agent.learn(x.astype(np.float32), a, r, x2.astype(np.float32), bool(d))  # the third fills the batch: one step
    idx = [draw.randrange(3) for _ in range(3)]
    f32 = lambda v: np.array(v, dtype=np.float32).astype(np.float64)  # noqa: E731  (the buffer stores float32)
    batch = (
        np.stack([f32(steps[i][0]) for i in idx]), np.array([steps[i][1] for i in idx]),
        np.array([steps[i][2] for i in idx]), np.stack([f32(steps[i][3]) for i in idx]), np.array([steps[i][4] for i in idx]),
    )
    expected = numpy_dqn_step(params, target_params, batch, 0.8, 0.01, double)
    other = numpy_dqn_step(params, target_params, batch, 0.8, 0.01, not double)
    assert any(not np.allclose(e, o) for e, o in zip(expected, other))  # the batch tells the two targets apart
    assert agent.values.gradient_steps == 1
    for got, want in zip(agent.values.online.parameters(), expected):
        np.testing.assert_allclose(got.detach().numpy(), want, rtol=1e-4, atol=1e-5)


def first_choices(values):
    """A stand-in for ``env.blocked_actions``: in each state of ``x``, the actions
    ``values``' online or target network ranks first are blocked."""
    def blocked(x):
        with torch.no_grad():
            t = torch.from_numpy(np.asarray(x, np.float32))
            online, target = values.online(t).argmax(-1).numpy(), values.target(t).argmax(-1).numpy()
        return (np.arange(4) == online[..., None]) | (np.arange(4) == target[..., None])
    return blocked


@pytest.mark.parametrize("double", [True, False])
def test_skip_blocked_leaves_the_blocked_moves_out_of_the_targets_max(double):
    net = NetworkConfig(hidden_units=4, hidden_layers=1, batch_size=3, learning_starts=10, learn_rate=0.01,
                        double=double, untried_first=False, prioritized=False, skip_blocked=True)
    agent = dqn(LearnConfig(discount=0.8, network=net), 4, seed=7)
    with torch.no_grad():  # a target that ranks the actions in reverse
        for p in list(agent.values.target.parameters())[-2:]:
            p.mul_(-1.0)
    agent.values.blocked = blocked = first_choices(agent.values.copy())
    params = [p.detach().numpy().astype(np.float64).copy() for p in agent.values.online.parameters()]
    target_params = [p.detach().numpy().astype(np.float64).copy() for p in agent.values.target.parameters()]
    gen = np.random.default_rng(2)
    steps = [(gen.normal(size=N_FEATURES), a, r, gen.normal(size=N_FEATURES), 0.0) for a, r in ((0, -1.0), (3, 5.0), (1, -3.0))]
    for x, a, r, x2, d in steps:  # fewer than learning_starts: stored, no step
        agent.learn(x.astype(np.float32), a, r, x2.astype(np.float32), bool(d))
    assert agent.values.gradient_steps == 0
    agent._rng = random.Random(3)
    loss = agent.train_step()
    draw = random.Random(3)
    idx = [draw.randrange(3) for _ in range(3)]
    f32 = lambda v: np.array(v, dtype=np.float32).astype(np.float64)  # noqa: E731
    batch = tuple(np.array([f32(steps[i][k]) if k in (0, 3) else steps[i][k] for i in idx]) for k in range(5))
    q = forward(params, batch[0])[0][np.arange(3), batch[1].astype(int)]

    def huber(y):
        d = np.abs(q - y)
        return float(np.mean(np.where(d < 1, 0.5 * d * d, d - 0.5)))

    want = huber(numpy_targets(params, target_params, batch, 0.8, double, blocked))
    unmasked = huber(numpy_targets(params, target_params, batch, 0.8, double))
    assert abs(want - unmasked) > 1e-3  # the mask changes the targets here
    assert loss == pytest.approx(want, rel=1e-5)


def test_parameter_shapes_are_the_state_dicts():
    agent = dqn(LearnConfig(network=NetworkConfig(hidden_units=7, hidden_layers=2)), 3, seed=0)
    assert [(n, tuple(t.shape)) for n, t in agent.values.online.state_dict().items()] == parameter_shapes((N_FEATURES, 7, 7, 3))


def train_a_little(seed: int) -> dict[str, np.ndarray]:
    net = NetworkConfig(hidden_units=8, batch_size=4, learning_starts=4, target_update=3)
    agent = dqn(LearnConfig(network=net), 3, seed=seed)
    rng = random.Random(f"episode:{seed}")
    x = vec()
    for step in range(40):
        action, _ = agent.act(x, 0.5, rng)
        x2 = vec(np.sin(step), np.cos(step), (step % 5) / 5, action / 3)
        agent.learn(x, action, -1.0 if action else 1.0, x2, step % 9 == 8)
        x = x2
    return agent.values.to_arrays()


def test_the_same_seed_gives_byte_identical_weights_and_another_seed_does_not():
    a, b, c = train_a_little(0), train_a_little(0), train_a_little(1)
    assert a.keys() == b.keys()
    assert all(a[k].tobytes() == b[k].tobytes() for k in a)
    assert a["online"].tobytes() != c["online"].tobytes()


def test_weights_do_not_touch_torchs_global_generator():
    before = torch.random.get_rng_state().clone()
    train_a_little(0)
    assert torch.equal(before, torch.random.get_rng_state())


def test_without_torch_dqn_says_how_to_install_it_in_one_line():
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "from uarm_tui.learn.function_values import NetworkValues\n"
        "from uarm_tui.learn.network_config import NetworkConfig\n"
        "from uarm_tui.errors import UarmError\n"
        "try:\n    NetworkValues(10, 2, NetworkConfig(), 0)\nexcept UarmError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.count("\n") == 1 and "pip install 'uarm-tui[deep]'" in out and "torch==2.13.0" in out


def test_a_network_actor_imports_no_torch_module_its_fork_server_did_not_preload():
    """What a network's actors fork from (the actors' preload and TORCH_PRELOAD_MODULES) holds
    every heavy torch module a dqn agent's first episodes import: torch._dynamo, which the
    first optimiser step pulls in (about 900 modules, 1.2 s of CPU in each actor otherwise)."""
    code = (
        "import random, sys\n"
        "from uarm_tui.learn.actors.local import ACTOR_PRELOAD\n"
        "from uarm_tui.learn.function_values import TORCH_PRELOAD_MODULES\n"
        "for name in ACTOR_PRELOAD + list(TORCH_PRELOAD_MODULES):\n    __import__(name)\n"
        "before = set(sys.modules)\n"
        "from uarm_tui.learn.agents import make_agent\n"
        "from uarm_tui.learn.config import LearnConfig\n"
        "from uarm_tui.learn.episode import run_episode\n"
        "from uarm_tui.learn.network_config import NetworkConfig\n"
        "from uarm_tui.sim.config import SceneConfig\n"
        "from uarm_tui.sim.factory import make_env\n"
        "env = make_env(SceneConfig(observation='features'))\n"
        "agent = make_agent('dqn', None, LearnConfig(network=NetworkConfig(hidden_units=8, learning_starts=2, batch_size=2)), env, 0)\n"
        "for e in range(3):\n    run_episode(env, agent, e + 1, 0.5, random.Random(e))\n"
        "assert agent.values.learnt_from > 0\n"
        "print(sorted(m for m in set(sys.modules) - before if m.startswith(('torch._dynamo', 'torch._inductor'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout == "[]\n", out.stdout[:500]
