"""The values protocol (learn/values.py): a learner whose values are not a QTable
plugs into every reader without a special case.

The fake learner below keeps its values in a dict of numpy rows and saves them
as its own kind of arrays. It trains through the real ``train`` command, is
tested by ``test`` (which records a replay), its replays pass ``replay
--verify``, and the heatmap's model, the distance to Q* and the pick-from map
read it, all through ``LearnedValues`` alone.
"""

from __future__ import annotations

import json
import random
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from uarm_tui.learn.agents import LEARNERS, LearnerEntry
from uarm_tui.learn.learner import LearnerBase
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.qstar import QStar, distance, greedy_optimal
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.storage import load_table
from uarm_tui.learn.values import LearnedValues, ValuesKind
from uarm_tui.replay.format import load_replay
from uarm_tui.replay.verify import verify_replay
from uarm_tui.ui.models.heatmap_model import heat_views
from uarm_tui.ui.models.pickmap_model import pick_map

from cli_helpers import run_cli

FAKE_KIND = "fake-rows"


class DictValues:
    """Values in a dict of numpy rows: not a QTable, nothing shared with it."""

    kind = FAKE_KIND

    def __init__(self, n_states: int, n_actions: int) -> None:
        self.n_states, self._n_actions = n_states, n_actions
        self.q: dict[int, np.ndarray] = {}

    @property
    def n_actions(self) -> int:
        return self._n_actions

    def __len__(self) -> int:
        return len(self.q)

    def action_values(self, obs: Any) -> np.ndarray:
        row = self.q.get(obs)
        return np.zeros(self._n_actions) if row is None else row.copy()

    blocked = None

    def greedy_action(self, obs: Any) -> int:
        return int(np.argmax(self.action_values(obs)))

    def has_values(self, obs: Any) -> bool:
        return obs in self.q

    def copy(self) -> "DictValues":
        other = DictValues(self.n_states, self._n_actions)
        other.q = {k: v.copy() for k, v in self.q.items()}
        return other

    def to_arrays(self) -> dict[str, np.ndarray]:
        keys = sorted(self.q)
        rows = np.array([self.q[k] for k in keys], dtype="<f8").reshape(len(keys), self._n_actions)
        return {"obs": np.array(keys, dtype="<i8"), "q": rows}

    def manifest_fields(self) -> dict[str, Any]:
        return {"n_states": self.n_states, "n_actions": self._n_actions}


def _check(m: Mapping[str, Any], shapes: Mapping[str, tuple[int, ...]], n_states: int, n_actions: int) -> str | None:
    return None if shapes["q"] == (shapes["obs"][0], n_actions) else f"q has shape {shapes['q']}"


def _load(arrays: Mapping[str, np.ndarray], m: Mapping[str, Any], n_states: int, n_actions: int) -> DictValues:
    v = DictValues(n_states, n_actions)
    v.q = {int(k): row.copy() for k, row in zip(arrays["obs"].tolist(), arrays["q"])}
    return v


class FakeLearner(LearnerBase):
    """Epsilon-greedy Q-learning on DictValues, written against the Learner protocol only."""

    name = "fake"
    choices_replayable = True

    @classmethod
    def initial_values(cls, env: Any, config: LearnConfig, seed: int = 0) -> DictValues:
        return DictValues(int(env.observation_space.n), int(env.action_space.n))

    def __init__(self, values: DictValues, config: LearnConfig) -> None:
        super().__init__()
        self.values, self.config = values, config

    def begin_episode(self) -> None:
        pass

    def flush(self) -> None:
        pass

    def behaviour_epsilon(self, epsilon: float) -> float:
        return epsilon

    def choose(self, row: Sequence[float], epsilon: float, rng: random.Random) -> tuple[int, bool]:
        if rng.random() < epsilon:
            return rng.randrange(len(row)), True
        return int(np.argmax(row)), False

    def act(self, obs: Any, epsilon: float, rng: random.Random) -> tuple[int, bool]:
        return self.choose(self.values.action_values(obs).tolist(), epsilon, rng)

    def greedy(self, obs: Any) -> int:
        return self.values.greedy_action(obs)

    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
        v = self.values
        row = v.q.setdefault(obs, np.zeros(v.n_actions))
        target = reward if terminated else reward + self.config.discount * float(v.action_values(next_obs).max())
        row[action] += self.config.learn_rate * (target - row[action])


@pytest.fixture
def fake(monkeypatch):
    storage = ValuesKind(FAKE_KIND, {"obs": ("<i8", 1), "q": ("<f8", 2)}, _check, _load)
    monkeypatch.setitem(LEARNERS, FakeLearner.name, LearnerEntry(FakeLearner.name, FakeLearner, storage))  # the one registry line
    return FakeLearner


def test_fake_values_are_learned_values_and_not_a_table() -> None:
    v = DictValues(10, 4)
    assert isinstance(v, LearnedValues) and not isinstance(v, QTable)
    assert isinstance(QTable(10, 4), LearnedValues)


def test_train_test_record_and_verify_a_learner_that_is_not_a_table(fake, capsys, tmp_path) -> None:
    out, replays = tmp_path / "tables", tmp_path / "replays"
    rc, stdout, err = run_cli(
        capsys, "train", "--agent", "fake", "--episodes", "40", "--record-every", "20", "--out-dir", str(out),
        "--replays-dir", str(replays), "--json",
    )
    assert rc == 0, err
    result = json.loads(stdout)
    loaded = load_table(out / "fake-seed0.npz")
    assert type(loaded.values) is DictValues and len(loaded.values) == result["visited_states"] > 0
    assert loaded.manifest["values_kind"] == FAKE_KIND and loaded.agent == "fake"

    record = tmp_path / "greedy.jsonl"
    rc, stdout, err = run_cli(capsys, "test", "--table", str(out / "fake-seed0.npz"), "--record", str(record), "--json")
    assert rc == 0, err
    greedy = load_replay(record)
    assert greedy.header["table_checksum"] == loaded.manifest["checksum"]  # table_checksum of the fake's arrays
    first = greedy.steps[0]
    assert first.q_values == tuple(loaded.values.action_values(first.obs).tolist())  # recorded through the protocol

    trained = sorted(replays.glob("fake-seed0-*every*.jsonl"))
    assert len(trained) == 2  # episodes 20 and 40: epsilon-greedy, so verify re-derives choose()
    for path in [record, *trained]:
        v = verify_replay(load_replay(path))
        assert v.ok, v.summary()
        assert v.steps_checked == len(load_replay(path).steps)


def test_verify_catches_a_recorded_choice_the_fake_would_not_make(fake, capsys, tmp_path) -> None:
    """The check is real: alter one recorded Q-value so the greedy action differs."""
    run_cli(capsys, "train", "--agent", "fake", "--episodes", "5", "--out-dir", str(tmp_path), "--no-replays")
    record = tmp_path / "greedy.jsonl"
    assert run_cli(capsys, "test", "--table", str(tmp_path / "fake-seed0.npz"), "--record", str(record))[0] == 0
    lines = record.read_text().splitlines()
    step = json.loads(lines[1])
    q = step["q_values"]
    other = (step["action"] + 1) % len(q)
    q[other] = max(q) + 1.0
    lines[1] = json.dumps(step)
    record.write_text("\n".join(lines) + "\n")
    v = verify_replay(load_replay(record))
    assert not v.ok and v.difference.field == "action"


def test_heatmap_qstar_and_pick_map_read_a_learner_that_is_not_a_table(fake, default_env) -> None:
    env = default_env  # the session's default scene (conftest.py): Q* below walks its whole graph, simulated once a run
    run = TrainingRun(env, RunState(LearnConfig(max_episodes=30, min_episodes=0), 0, "fake"))
    for _ in range(30):
        run.run_one()
    values = run.values
    assert type(values) is DictValues and len(values) > 0

    code = env.start_obs
    obs = env.observe(code)
    heat = heat_views(env.lattice, env.codec, values, code, "t", env.observe, env.view)
    learnt = values.q[obs]
    cells = {c.key: c.value for c in heat.actions.cells()}
    assert [cells[a] for a in range(values.n_actions)] == learnt.tolist()
    assert heat.actions.best == int(np.argmax(learnt))
    position = heat.positions.cell(heat.positions.current)
    assert position.value == pytest.approx(float(learnt.max()))

    qs = QStar.compute(env, run.learn.discount)
    expected, success = 0.0, False
    code, seen = env.start_obs, 0
    while seen < env.scene.max_actions:  # an independent walk of the greedy path through the exact model
        a = int(np.argmax(values.q.get(env.observe(code), np.zeros(values.n_actions))))
        expected = max(expected, abs(float(values.q.get(env.observe(code), np.zeros(values.n_actions))[a]) - qs.value(code, a)))
        t = env.transition(code, a)
        seen += 1
        if t.terminated:
            success = bool(t.success)
            break
        code = int(t.obs)
    assert distance(values, env, run.learn.discount, qs) == pytest.approx(expected)
    assert success or not greedy_optimal(values, env, run.learn.discount, qs)  # a failing greedy path is not optimal

    (mark,) = pick_map(run).marks  # the default scene: one layout
    assert (mark.success, mark.actions) == (success, seen)
