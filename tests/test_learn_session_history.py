"""A long-lived session (the dashboard) saves its table with the episode CSV and
log that a headless ``train`` of the same episodes writes: same rows, same bytes."""

from __future__ import annotations

import json

from cli_helpers import run_cli

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.session_history import SessionHistory
from uarm_tui.learn.storage import load_table
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState

EPISODES = 60


def _session_save(directory, episodes=EPISODES, history=None, run=None):
    if run is None:
        run, history = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 0)), SessionHistory()
        run.observe(history)
    for _ in range(episodes):
        run.run_one()
    return run, history, history.save_new(directory, "dash", run.values, run.manifest(), run.progress.episodes)


def test_saved_csv_is_the_headless_runs_csv(capsys, work):
    _, history, saved = _session_save(work)
    rc, out, err = run_cli(capsys, "train", "--episodes", str(EPISODES), "--no-replays", "--json", "--out-dir", "out")
    assert rc == 0, err
    headless = json.loads(out)
    assert saved.name == "dash.npz"
    assert (work / "dash.episodes.csv").read_bytes() == (work / "out" / "seed0.episodes.csv").read_bytes()
    assert "first success" in (work / "dash.log").read_text() or "saved" in (work / "dash.log").read_text()
    loaded = load_table(saved)
    assert loaded.progress["episodes"] == headless["total_episodes"]
    history.close()


def test_a_second_save_takes_a_new_name_and_a_resume_accepts_it(capsys, work):
    run, history, first = _session_save(work)
    before = first.read_bytes()
    run, history, second = _session_save(work, 10, history, run)
    assert second.name == "dash-2.npz" and first.read_bytes() == before
    assert len((work / "dash-2.episodes.csv").read_text().splitlines()) == 1 + EPISODES + 10
    rc, out, err = run_cli(capsys, "train", "--table", str(second), "--force", "--episodes", "5", "--no-replays", "--json")
    assert rc == 0, err  # the CSV's digest in the manifest matches its rows
    assert json.loads(out)["total_episodes"] == EPISODES + 15


def test_rows_past_the_saved_episode_are_left_out(work):
    run = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 0))
    history = SessionHistory()
    run.observe(history)
    for _ in range(20):
        run.run_one()
    saved = history.save_new(work, "early", run.values, run.manifest(), 12)
    rows = (work / "early.episodes.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == list(range(1, 13))
    assert load_table(saved).manifest["episode_csv"]["rows"] == 12
