"""Random layouts, the learning side: the generalised stopping rule, ``test --layouts``,
and replays that record (and re-create) their start layout."""

from __future__ import annotations

import contextlib
import io
import json
import os

import pytest
from cli_helpers import run_cli

from uarm_tui.cli import main
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.stopping import LAYOUT_CHECK_EVERY
from uarm_tui.learn.run import TrainingRun
from uarm_tui.replay.format import load_replay
from uarm_tui.replay.verify import verify_replay
from uarm_tui.sim.factory import scene_from_mapping
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState

SMALL_RANDOM = """
[scene.layout]
object = "random"

[learn]
epsilon = 0.3
epsilon_decay = 1e-5
learn_rate = 1.0
min_episodes = 0
max_episodes = 40000
"""


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """The report's scene with the object anywhere the gripper reaches (a handful of
    layouts), trained to the generalised stopping rule through the real command."""
    d = tmp_path_factory.mktemp("layouts")
    (d / "small.toml").write_text(SMALL_RANDOM)
    out, here = io.StringIO(), os.getcwd()
    os.chdir(d)
    try:
        with contextlib.redirect_stdout(out):
            rc = main(["train", "--config", "small.toml", "--json", "--out-dir", "out", "--replays-dir", "replays"])
    finally:
        os.chdir(here)
    assert rc == 0
    return d, json.loads(out.getvalue())


def test_training_stops_when_the_greedy_policy_is_optimal_on_every_layout(trained):
    d, res = trained
    assert res["stop_reason"] == "stopping_rule"
    assert res["total_episodes"] % LAYOUT_CHECK_EVERY == 0  # the rule is checked at the documented interval


def test_test_layouts_reports_every_layout_optimal(capsys, trained):
    d, res = trained
    rc, out, err = run_cli(capsys, "test", "--table", str(d / res["table"]), "--layouts", "--json")
    assert rc == 0, err
    report = json.loads(out)
    assert len(report["layouts"]) > 1
    assert report["success_rate"] == 1.0 and report["optimal_rate"] == 1.0
    assert {r["index"] for r in report["layouts"]} == set(range(len(report["layouts"])))


def test_an_untrained_policy_is_not_reported_optimal(capsys, trained, tmp_path):
    """The same report can fail: a table after a handful of episodes is not optimal everywhere."""
    d, _ = trained
    rc, out, err = run_cli(
        capsys, "train", "--config", str(d / "small.toml"), "--episodes", "20", "--no-replays", "--json",
        "--out-dir", str(tmp_path),
    )
    assert rc == 0, err
    rc, out, err = run_cli(capsys, "test", "--table", json.loads(out)["table"], "--layouts", "--json")
    assert rc == 0 and json.loads(out)["optimal_rate"] < 1.0


def test_replays_record_their_layout_and_verify_re_creates_it(trained):
    d, _ = trained
    replays = sorted((d / "replays").glob("*.jsonl"))
    assert replays
    layouts = set()
    for p in replays:
        replay = load_replay(p)
        assert "layout" in replay.header
        layouts.add(replay.header["layout"])
        assert verify_replay(replay).ok, verify_replay(replay).summary()


def test_episodes_draw_their_layout_from_the_run_seed():
    """Same seed, same layouts episode by episode; another seed, another sequence."""
    scene = scene_from_mapping({"layout": {"object": "random"}})

    def layouts(seed):
        t = TrainingRun(PickPlaceEnv(scene), RunState(LearnConfig(), seed))
        return [t.train_episode().layout for _ in range(40)]

    first = layouts(0)
    assert first == layouts(0) and first != layouts(1)
    assert len(set(first)) > 1


def test_a_plain_test_episode_starts_in_the_first_layout_every_time(capsys, trained, tmp_path):
    """``test`` without ``--layouts`` plays the first layout, as train's greedy test does
    (it once drew the layout with an unseeded generator: another one each run)."""
    d, res = trained
    layouts = set()
    for k in range(3):
        path = tmp_path / f"t{k}.jsonl"
        rc, out, err = run_cli(capsys, "test", "--table", str(d / res["table"]), "--record", str(path), "--quiet")
        assert rc == 0, err
        layouts.add(load_replay(path).header["layout"])
    assert layouts == {0}
