"""A new learner is one file plus one registry line: tests/toy_learner.py, registered at
run time by ``register_learner(ENTRY)`` and nothing else, runs through ``train``, ``test``,
replays and ``replay --verify``, the heatmap's model, parallel actors and ``compare``."""

from __future__ import annotations

import json

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import LEARNERS, LearnerEntry, learner_names, register_learner
from uarm_tui.learn.storage import load_table
from uarm_tui.replay.format import load_replay
from uarm_tui.sim.factory import make_env
from uarm_tui.ui.models.heatmap_model import heat_views

from cli_helpers import run_cli
from toy_learner import ENTRY, MonteCarloToy

NAME = ENTRY.name


@pytest.fixture
def toy():
    register_learner(ENTRY)  # the one registry line
    yield ENTRY
    LEARNERS.pop(NAME, None)


def test_registering_adds_the_name_everywhere_names_are_read_and_refuses_a_clash(toy):
    assert NAME in learner_names()
    register_learner(ENTRY)  # the same entry again: nothing
    with pytest.raises(UarmError, match="already registered"):
        register_learner(LearnerEntry(NAME, MonteCarloToy, hogwild="table"))


def test_without_the_registration_the_cli_does_not_know_it(capsys, tmp_path):
    rc, _, err = run_cli(capsys, "train", "--agent", NAME, "--episodes", "1", "--out-dir", str(tmp_path))
    assert rc == 2 and "invalid choice" in err


def test_train_test_replays_verify_and_the_heatmap(toy, capsys, tmp_path):
    out, replays = tmp_path / "tables", tmp_path / "replays"
    rc, stdout, err = run_cli(
        capsys, "train", "--agent", NAME, "--episodes", "40", "--record-every", "20", "--out-dir", str(out),
        "--replays-dir", str(replays), "--json",
    )
    assert rc == 0, err
    table = out / f"{NAME}-seed0.npz"
    loaded = load_table(table)
    assert loaded.agent == NAME and json.loads(stdout)["visited_states"] == len(loaded.values) > 0
    # Monte-Carlo's returns are sums of the move rewards (-1 each): the learnt values are negative, none above 0
    assert max(max(r) for r in loaded.values.rows.values()) <= 0.0 < -min(min(r) for r in loaded.values.rows.values())

    record = tmp_path / "greedy.jsonl"
    rc, _, err = run_cli(capsys, "test", "--table", str(table), "--record", str(record))
    assert rc == 0, err
    trained = sorted(replays.glob(f"{NAME}-seed0-*every*.jsonl"))
    assert len(trained) == 2  # episodes 20 and 40, epsilon-greedy: verify re-derives choose()
    for path in (record, *trained):
        rc, stdout, err = run_cli(capsys, "replay", "--verify", str(path))
        assert rc == 0, stdout + err
        assert load_replay(path).header["agent"] == NAME

    env = make_env(loaded.scene)
    code = env.start_obs
    heat = heat_views(env.lattice, env.codec, loaded.values, code, "t", env.observe, env.view)
    cells = {c.key: c.value for c in heat.actions.cells()}
    assert [cells[a] for a in range(env.action_space.n)] == loaded.values.values(env.observe(code))


def test_parallel_actors_play_for_it(toy, capsys, tmp_path):
    """Rounds of 2 actor processes: the registration travels with each actor's spec."""
    rc, stdout, err = run_cli(
        capsys, "train", "--agent", NAME, "--actors", "2", "--publish-every", "4", "--episodes", "16",
        "--out-dir", str(tmp_path), "--no-replays", "--json",
    )
    assert rc == 0, err
    result = json.loads(stdout)
    assert result["actors"]["actors"] == 2, result["actors"]
    loaded = load_table(tmp_path / f"{NAME}-seed0.npz")
    assert loaded.progress["episodes"] == 16 and len(loaded.values) > 0


@pytest.mark.parametrize("workers", ["1", "2"])  # in this process; a pool whose workers register it too
def test_compare_races_it(toy, capsys, tmp_path, workers):
    rc, stdout, err = run_cli(
        capsys, "compare", "--agents", f"{NAME},qlearning", "--seeds", "0-1", "--episodes", "5", "--workers", workers,
        "--out", str(tmp_path / "race"), "--json",
    )
    assert rc == 0, err
    result = json.loads(stdout)
    assert [row["group"]["agent"] for row in result["table"]] == [NAME, "qlearning"]
    assert result["runs"] == 4 and not result["failed"]
