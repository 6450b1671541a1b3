"""What training must show, through the real ``uarm-tui train`` command (in-process).

Seeds 0-4 stop by the stopping rule and then test optimally; the random agent
almost never succeeds; the same seed gives the same bytes; resuming equals an
uninterrupted run.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from uarm_tui.cli import main
from uarm_tui.learn.episode_log import CSV_HEADER
from uarm_tui.learn.solver import solve
from uarm_tui.learn.storage import load_table
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState

# every train run of the module steps one model of the default scene (conftest): these tests
# are about episodes, files and stops, which a model's outcomes do not depend on being shared
pytestmark = pytest.mark.usefixtures("shared_models")


def train(capsys, out_dir, *args: str) -> dict:
    rc = main(["train", "--out-dir", str(out_dir), "--no-replays", "--json", *args])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


@pytest.fixture
def optimum(default_optimum):
    return default_optimum


@pytest.mark.parametrize("seed", range(5))
def test_default_training_stops_by_the_rule_and_tests_optimally(capsys, tmp_path, optimum, seed):
    res = train(capsys, tmp_path, "--seed", str(seed))
    assert res["stopped_by_rule"] is True and res["stop_reason"] == "stopping_rule"
    assert 2500 <= res["total_episodes"] <= 10_000
    assert res["test"] == {**res["test"], "success": True, "explorations": 0}
    assert res["test"]["steps"] == optimum.least_actions == 5
    assert res["test"]["reward"] == optimum.best_return == 12.0
    assert res["first_success"] is not None and res["first_optimal"] is not None
    assert res["first_success"] <= res["first_optimal"] <= res["total_episodes"]
    csv = (tmp_path / f"seed{seed}.episodes.csv").read_text().splitlines()
    assert len(csv) == 1 + res["total_episodes"]
    assert csv[-1].startswith(f"{res['total_episodes']},1,12,5,0,")  # the episode that fired the rule
    loaded = load_table(tmp_path / f"seed{seed}.npz")
    assert loaded.manifest["progress"]["episodes"] == res["total_episodes"]
    assert res["table_bytes"] < 1_000_000


def test_random_agent_succeeds_in_under_one_percent_of_2000_episodes(capsys, tmp_path):
    res = train(capsys, tmp_path, "--agent", "random", "--episodes", "2000")
    assert res["episodes"] == 2000 and res["stop_reason"] == "episode_budget"
    rows = (tmp_path / "random-seed0.episodes.csv").read_text().splitlines()[1:]
    successes = sum(int(r.split(",")[1]) for r in rows)
    explorations = sum(int(r.split(",")[4]) for r in rows)
    actions = sum(int(r.split(",")[3]) for r in rows)
    assert successes == res["successes"] < 20
    assert explorations == actions  # the benchmark always explores


def test_same_seed_same_csv_bytes_other_seed_differs(capsys, tmp_path):
    for name, seed in (("a", "7"), ("b", "7"), ("c", "8")):
        train(capsys, tmp_path, "--seed", seed, "--episodes", "400", "--name", name)
    a, b, c = ((tmp_path / f"{n}.episodes.csv").read_bytes() for n in "abc")
    assert a == b
    assert a != c
    assert a.startswith(CSV_HEADER.encode())
    ta, tb = load_table(tmp_path / "a.npz").values, load_table(tmp_path / "b.npz").values
    assert ta == tb


def test_resume_equals_an_uninterrupted_run(capsys, tmp_path):
    # 1400 + up to 1900 episodes (seed 1 stops at about 3200) crosses the first success, the first optimal
    # policy and the stopping rule, so all of the progress must carry over.
    whole = train(capsys, tmp_path, "--seed", "1", "--episodes", "3300", "--name", "whole")
    first = train(capsys, tmp_path, "--seed", "1", "--episodes", "1400", "--name", "part")
    assert whole["stop_reason"] == "stopping_rule" and first["stop_reason"] == "episode_budget"
    rest = train(capsys, tmp_path, "--table", str(tmp_path / "part.npz"), "--episodes", "1900", "--name", "resumed")
    assert rest["first_episode"] == 1401
    assert rest["total_episodes"] == whole["total_episodes"]
    assert rest["stop_reason"] == whole["stop_reason"]
    a, b = load_table(tmp_path / "whole.npz"), load_table(tmp_path / "resumed.npz")
    sa, va = a.values.to_arrays().values()
    sb, vb = b.values.to_arrays().values()
    assert np.array_equal(sa, sb) and np.array_equal(va, vb)
    assert a.manifest["checksum"] == b.manifest["checksum"]
    assert a.manifest["progress"] == b.manifest["progress"]
    assert (tmp_path / "whole.episodes.csv").read_bytes() == (tmp_path / "resumed.episodes.csv").read_bytes()
    assert [h["episodes"] for h in b.manifest["history"]] == [[1, 1400], [1401, whole["total_episodes"]]]
    assert rest["test"] == whole["test"]


def test_resume_takes_seed_and_settings_from_the_table(capsys, tmp_path):
    train(capsys, tmp_path, "--seed", "5", "--episodes", "30", "--epsilon", "0.5", "--name", "p")
    res = train(capsys, tmp_path, "--table", str(tmp_path / "p.npz"), "--episodes", "10", "--name", "q")
    assert res["seed"] == 5
    loaded = load_table(tmp_path / "q.npz")
    assert loaded.learn.epsilon == 0.5
    rows = (tmp_path / "q.episodes.csv").read_text().splitlines()
    assert rows[31].split(",")[0] == "31" and float(rows[31].split(",")[5]) == pytest.approx(0.5 - 30 * 0.5e-4)


def test_first_optimal_is_the_first_episode_after_which_the_greedy_policy_is_optimal(optimum):
    """Checked after every episode, failed ones included: an independent full greedy
    episode after each training episode finds the same first one."""
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import TrainingRun

    trainer = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 0), optimum=optimum)
    seen = None
    for r in trainer.episodes(budget=1_700):
        g = trainer.test_episode()
        if seen is None and g.success and g.actions == optimum.least_actions and g.reward >= optimum.best_return:
            seen = r.episode
            break
    assert seen is not None
    assert trainer.progress.first_optimal == seen


def test_episodes_raise_the_episode_cap(capsys, tmp_path):
    """--episodes N asks for N episodes: a lower --max-episodes is raised to fit them."""
    res = train(capsys, tmp_path, "--episodes", "30", "--max-episodes", "20", "--min-episodes", "25")
    assert res["total_episodes"] == 30 and res["stop_reason"] == "episode_budget"
    assert load_table(res["table"]).learn.max_episodes == 30


def test_the_greedy_check_leaves_the_training_episode_where_it_ended(optimum):
    """The check after every episode walks the model, not the environment: the
    environment (and the dashboard's picture of it) still shows the episode just
    played, not the greedy rollout."""
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import TrainingRun

    env = PickPlaceEnv()
    trainer = TrainingRun(env, RunState(LearnConfig(), 0), optimum=optimum)
    for _ in range(30):
        r = trainer.train_episode(record=True)
        assert env.codec.encode(env.state) == r.steps[-1].next_obs
        assert env.steps == r.actions
