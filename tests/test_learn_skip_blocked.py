"""``[learn.network] skip_blocked``: the env's ``blocked_actions`` against what
stepping the env through its public API does (a blocked move changes nothing),
and the function learners' choices, greedy policy and targets leaving them out."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.learn.agents import make_agent
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.network_config import NetworkConfig
from uarm_tui.sim.factory import load_scene, make_env
from uarm_tui.sim.interface import RELATIVE_MOVES

SCENES = Path(__file__).resolve().parent.parent / "scenes"
MOVES = len(RELATIVE_MOVES)


def walk(env, steps: int, seed: int):
    """``(obs, blocked, action, next_obs, reward)`` of a random walk through ``reset``/``step``
    that mostly moves (and heads for the faces: each episode keeps to one direction a while)."""
    rng = random.Random(seed)
    obs, _ = env.reset(seed=seed)
    out, heading = [], 0
    for k in range(steps):
        if k % 7 == 0:
            heading = rng.randrange(MOVES)
        action = heading if rng.random() < 0.7 else rng.randrange(int(env.action_space.n))
        blocked = env.blocked_actions(obs)
        nxt, reward, terminated, truncated, _ = env.step(action)
        out.append((np.array(obs, copy=True), blocked, action, np.array(nxt, copy=True), reward))
        obs = nxt
        if terminated or truncated:
            obs, _ = env.reset()
    return out


@pytest.mark.parametrize("scene", ["anywhere.toml", "wide-features.toml"])
def test_a_move_is_blocked_exactly_when_stepping_it_changes_nothing(scene):
    env = make_env(load_scene(SCENES / scene))
    steps = walk(env, 3000, seed=5)
    moves = [(o, b, a, n, r) for o, b, a, n, r in steps if a < MOVES]
    stayed = [np.array_equal(o, n) for o, b, a, n, r in moves]  # (the reward is a move's: -1, or -3 engaged and empty)
    said = [bool(b[a]) for o, b, a, n, r in moves]
    assert said == stayed
    assert 100 < sum(said) < len(said) - 100  # both kinds were met, often
    assert not any(b[MOVES:].any() for _, b, _, _, _ in steps)  # engage and disengage are never blocked
    batch = np.stack([o for o, *_ in steps[:500]])
    np.testing.assert_array_equal(env.blocked_actions(batch), np.stack([b for _, b, *_ in steps[:500]]))


def agent_on(scene: str, name: str, skip: bool, **network):
    env = make_env(load_scene(SCENES / scene))
    net = NetworkConfig(hidden_units=8, hidden_layers=1, skip_blocked=skip, untried_first=False, **network)
    return env, make_agent(name, None, LearnConfig(network=net), env, seed=1)


@pytest.mark.parametrize("name", ["linear-q", "dqn"])
def test_no_choice_is_ever_a_blocked_move_and_without_the_setting_some_are(name):
    if name == "dqn":
        pytest.importorskip("torch")
    states = [(o, b) for o, b, *_ in walk(make_env(load_scene(SCENES / "anywhere.toml")), 1500, seed=2) if b.any()]
    picked = {}
    for skip in (True, False):
        env, agent = agent_on("anywhere.toml", name, skip)
        if name == "linear-q":  # a blocked move valued highest wherever it is blocked: "down" first
            agent.values.bias[:] = 0.0
            agent.values.bias[5] = 1.0
        rng = random.Random(0)
        chosen = []
        for obs, blocked in states:
            chosen.append(blocked[agent.greedy(obs)])
            chosen.append(blocked[agent.act(obs, 0.0, rng)[0]])
            chosen.append(blocked[agent.act(obs, 1.0, rng)[0]])  # a random action too
        picked[skip] = sum(chosen)
    assert picked[True] == 0
    assert picked[False] > 0  # the states and values do tempt a blocked move


def test_linear_q_bootstraps_from_the_best_move_that_can_be_made():
    env, agent = agent_on("anywhere.toml", "linear-q", True)
    obs, _ = env.reset(seed=0)
    floor = next(n for o, b, a, n, r in walk(env, 2000, seed=3) if env.blocked_actions(n)[5])  # "down" blocked there
    v = agent.values
    v.bias[:] = 0.0
    v.bias[5] = 100.0  # the blocked move valued far above the rest
    before = v.bias.copy()
    agent.learn(obs, 0, -1.0, floor, terminated=False)
    assert v.bias[0] < before[0]  # the target is -1 + discount * 0, not -1 + discount * 100


@pytest.mark.parametrize("skip", [True, False])
def test_the_heatmap_marks_and_values_what_the_greedy_policy_would_do(skip):
    """At a state where "down" is blocked and valued highest, the action view's mark
    is the greedy action and the position view's value at the gripper is its value."""
    from uarm_tui.ui.models.heatmap_model import heat_views

    env, agent = agent_on("wide-features.toml", "linear-q", skip)
    v = agent.values
    v.bias[:] = np.arange(8) / 10.0
    v.bias[5] = 5.0  # "down", blocked on the lowest level
    code = next(c for c in range(env.codec.n) if env.blocked_actions(env.observe(c))[5]
                and not env.codec.decode(c).terminal)
    obs = env.observe(code)
    heat = heat_views(env.lattice, env.codec, v, code, "t", env.observe, env.view)
    greedy = agent.greedy(obs)
    assert heat.actions.best == greedy == (7 if skip else 5)
    q = v.action_values(obs)
    assert heat.positions.cell(heat.positions.current).value == pytest.approx(q[greedy])


def test_verify_rederives_a_greedy_replay_with_the_blocked_moves_left_out(capsys, tmp_path):
    """A greedy replay of a skip_blocked learner verifies; raising a blocked move's
    recorded value above the rest changes nothing (the learner would skip it), raising
    another move's makes the check fail (so the check reads the values)."""
    import json

    from cli_helpers import run_cli
    from uarm_tui.replay.format import load_replay
    from uarm_tui.replay.verify import verify_replay

    config = tmp_path / "skip.toml"
    config.write_text((SCENES / "wide-features.toml").read_text().replace("\n[learn.network]\n", "\n[learn.network]\nskip_blocked = true\n"))
    out = tmp_path / "tables"
    rc, _, err = run_cli(capsys, "train", "--agent", "linear-q", "--config", str(config), "--episodes", "20",
                         "--out-dir", str(out), "--no-replays")
    assert rc == 0, err
    record = tmp_path / "greedy.jsonl"
    rc, _, err = run_cli(capsys, "test", "--config", str(config), "--table", str(out / "skip-linear-q-seed0.npz"),
                         "--record", str(record))
    assert rc == 0, err
    assert verify_replay(load_replay(record)).ok
    env = make_env(load_scene(config))
    lines = record.read_text().splitlines()
    steps = [json.loads(line) for line in lines[1:]]
    at = next(k for k, s in enumerate(steps) if env.blocked_actions(env.observe(s["obs"])).any())

    def altered(action_of) -> bool:
        step = dict(steps[at])
        q = list(step["q_values"])
        a = action_of(env.blocked_actions(env.observe(step["obs"])), step["action"])
        q[a] = max(q) + 1.0
        step["q_values"] = q
        path = tmp_path / f"altered-{a}.jsonl"
        path.write_text("\n".join([*lines[: at + 1], json.dumps(step), *lines[at + 2:]]) + "\n")
        return verify_replay(load_replay(path)).ok

    assert altered(lambda blocked, chosen: int(np.flatnonzero(blocked)[0]))
    assert not altered(lambda blocked, chosen: next(a for a in range(len(blocked)) if not blocked[a] and a != chosen))
