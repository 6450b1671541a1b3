"""What a new user trips over (issue 9): each test here failed before its fix."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import pytest
from cli_helpers import run_cli

from uarm_tui.replay.listing import replay_files
from uarm_tui.replay.recorder import replay_name
from uarm_tui.learn.run_state import RunState

ROOT = Path(__file__).resolve().parents[1]


def test_test_record_never_touches_the_shipped_replay(capsys, work):
    """In a checkout, replays/default-test.jsonl is shipped: `test --record` (twice)
    records next to it under fresh names and leaves it byte for byte."""
    (work / "replays").mkdir()
    shipped = work / "replays" / "default-test.jsonl"
    shutil.copy(ROOT / "replays" / "default-test.jsonl", shipped)
    before = shipped.read_bytes()
    names = []
    for _ in range(2):
        rc, out, err = run_cli(capsys, "test", "--record", "--json")
        assert rc == 0, err
        names.append(Path(json.loads(out)["replay"]).name)
    assert names == ["default-test-2.jsonl", "default-test-3.jsonl"]
    assert shipped.read_bytes() == before


def test_replays_of_another_agent_name_it():
    assert replay_name(0, 12, "every", agent="random") == "random-seed0-ep00012-every.jsonl"
    assert replay_name(0, 12, "every") == "seed0-ep00012-every.jsonl"


def test_replay_listing_sorts_episode_numbers_by_value(tmp_path):
    for episode in (100_000, 99_999, 5):
        (tmp_path / replay_name(0, episode, "every")).write_text("")
    assert [p.name for p in replay_files(tmp_path)] == [
        "seed0-ep00005-every.jsonl", "seed0-ep99999-every.jsonl", "seed0-ep100000-every.jsonl",
    ]


@pytest.mark.parametrize("key, table", [("epsilon", "learn"), ("step", "scene")])
def test_a_top_level_key_is_said_to_belong_in_its_table(capsys, work, key, table):
    (work / "c.toml").write_text(f"{key} = 0.2\n")
    rc, out, err = run_cli(capsys, "train", "--config", "c.toml", "--episodes", "1")
    assert rc == 2 and f"key {key} belongs in the [{table}] table" in err and "unknown table" not in err


def test_one_step_is_not_plural():
    from uarm_tui.commands.common import plural

    assert (plural(1, "step"), plural(10246, "step")) == ("1 step", "10,246 steps")


def test_the_progress_bar_has_a_total_and_an_eta(monkeypatch):
    """The bar counts towards the episode cap (what is left of it) and shows the time remaining."""
    from uarm_tui.commands.train_output import ProgressBar
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.sim.env import PickPlaceEnv

    monkeypatch.setattr("sys.stderr", io.StringIO())
    run = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(max_episodes=400, min_episodes=0), 0))
    with ProgressBar(True, run, None) as bar:
        assert bar.total == 400
        run.observe(bar)
        run.run_one()
        status = bar.status()
        assert (status.done, status.total) == (1, 400)
        assert any(f.text.startswith("ETA ") for f in status.fields)
    with ProgressBar(True, run, 30) as bar:
        assert bar.total == 30


def test_a_minimum_above_the_maximum_is_refused(capsys, work):
    rc, out, err = run_cli(capsys, "train", "--min-episodes", "200000", "--no-replays")
    assert rc == 2 and "min_episodes (200,000) is above learn.max_episodes (10,000)" in err
    assert not (work / "saved_tables").exists() or not any((work / "saved_tables").iterdir())
