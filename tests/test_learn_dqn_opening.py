"""``[learn.network] opening_epsilon`` / ``opening_steps``: dqn's opening against the
line written out by hand, and against what a run's episodes really did (how many of
their actions explored, the epsilon each logged) through the public run."""

from __future__ import annotations

import dataclasses

import pytest

from uarm_tui.learn.config import LearnConfig, learn_from_mapping
from uarm_tui.learn.network_config import NetworkConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.sim.factory import load_scene, make_env


def test_the_opening_is_the_line_from_its_epsilon_to_the_schedule_s_by_hand():
    net = NetworkConfig(opening_epsilon=1.0, opening_steps=400)
    assert net.opened(0.1, 0) == 1.0
    assert net.opened(0.1, 100) == pytest.approx(0.775)  # 1.0 + (0.1 - 1.0) * 100 / 400
    assert net.opened(0.1, 300) == pytest.approx(0.325)  # 1.0 - 0.9 * 0.75
    assert net.opened(0.1, 400) == 0.1 and net.opened(0.1, 10**6) == 0.1  # over: the schedule alone
    low = NetworkConfig(opening_epsilon=0.2, opening_steps=400)
    assert low.opened(0.5, 0) == 0.5  # never below the schedule
    assert NetworkConfig().opened(0.3, 0) == 0.3  # no opening by default


def test_the_opening_is_left_out_of_the_settings_data_unless_set():
    assert "opening_steps" not in NetworkConfig().to_dict() and "opening_epsilon" not in NetworkConfig().to_dict()
    plain = LearnConfig(network=NetworkConfig(hidden_units=8))
    assert "opening_steps" not in plain.to_dict()["network"]  # a key made before the opening existed is unchanged
    opened = LearnConfig(network=NetworkConfig(opening_epsilon=1.0, opening_steps=50))
    data = opened.to_dict()
    assert data["network"]["opening_steps"] == 50 and data["network"]["opening_epsilon"] == 1.0
    assert learn_from_mapping(data) == opened  # what a manifest or sweep key says reads back as the same settings


@pytest.mark.parametrize("steps", [0, 150])
def test_a_dqn_run_explores_and_logs_as_the_opening_says(steps):
    net = NetworkConfig(hidden_units=8, hidden_layers=1, learning_starts=10**6, untried_first=False,
                        opening_epsilon=1.0, opening_steps=steps)
    learn = LearnConfig(epsilon=0.1, epsilon_decay=0.0, max_episodes=60, min_episodes=10**6, network=net)
    env = make_env(dataclasses.replace(load_scene(None), observation="features"))
    run = TrainingRun(env, RunState(learn, 3, "dqn"))
    begun, episodes = 0, []
    for r in run.episodes():
        if r.greedy:
            continue
        episodes.append((begun, r))
        begun += r.actions
    assert len(episodes) == 60
    for at, r in episodes:
        expected = 0.1 if at >= steps else 1.0 - 0.9 * at / steps
        assert r.epsilon == pytest.approx(expected)
    first = episodes[0][1]
    if steps:
        assert first.explorations == first.actions  # epsilon 1: every action of the first episode is random
    during = [r for at, r in episodes if at < steps]
    after = [r for at, r in episodes if at >= steps]
    assert after and sum(r.explorations for r in after) / sum(r.actions for r in after) < 0.3  # epsilon 0.1
    if steps:
        assert sum(r.explorations for r in during) / sum(r.actions for r in during) > 0.5


def test_the_opening_is_a_network_setting_in_toml():
    learn = learn_from_mapping({"network": {"opening_epsilon": 1.0, "opening_steps": 12000}})
    assert dataclasses.asdict(learn.network)["opening_steps"] == 12000
