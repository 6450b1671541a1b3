"""ReplayRecorder: which episodes keep step records, which are saved, and under what names."""

from __future__ import annotations

import dataclasses

import json
from pathlib import Path

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.replay.format import load_replay
from uarm_tui.replay.recorder import ReplayRecorder, replay_name
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState


def recorder(d: Path, **kw) -> ReplayRecorder:
    return ReplayRecorder(d, scene=PickPlaceEnv().scene, learn=LearnConfig(), seed=0, agent="qlearning", **kw)


def test_names_say_what_they_hold() -> None:
    assert replay_name(0, 1234, "first-success") == "seed0-ep01234-first-success.jsonl"
    assert replay_name(7, 1300, "first-optimal") == "seed7-ep01300-first-optimal.jsonl"
    assert replay_name(0, 500, "every", copy=2) == "seed0-ep00500-every-2.jsonl"


def test_wants_until_first_success_then_every_nth(tmp_path: Path) -> None:
    r = recorder(tmp_path, every=100)
    assert all(r.wants(k, False) for k in (1, 2, 99, 101))
    assert [k for k in range(1, 401) if r.wants(k, True)] == [100, 200, 300, 400]
    plain = recorder(tmp_path)
    assert plain.wants(5, False) and not any(plain.wants(k, True) for k in range(1, 1000))


@pytest.mark.parametrize("every", [0, -3, 1.5, True])
def test_every_must_be_positive(tmp_path: Path, every) -> None:
    with pytest.raises(UarmError, match="--record-every"):
        recorder(tmp_path, every=every)


def test_unwritable_directory_is_refused_up_front(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(UarmError, match="exists and is not a directory"):
        recorder(f)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    """The default training run recorded as ``train`` records it, and how many episodes kept records."""
    env = PickPlaceEnv()
    trainer = TrainingRun(env, RunState(LearnConfig(), 0))
    rec = recorder(tmp_path_factory.mktemp("run"), every=1000, checksum=lambda: "ab" * 32)
    kept = []

    def wants(k: int) -> bool:
        w = rec.wants(k, trainer.progress.first_success is not None)
        if w:
            kept.append(k)
        return w

    for r in trainer.episodes(record=wants):
        rec.after_episode(trainer, r)
    return trainer, rec, kept


def test_saves_first_success_first_optimal_and_every(run) -> None:
    trainer, rec, kept = run
    p = trainer.progress
    names = [path.name for path in rec.saved]
    assert f"seed0-ep{p.first_success:05d}-first-success.jsonl" in names
    assert f"seed0-ep{p.first_optimal:05d}-first-optimal.jsonl" in names
    assert [n for n in names if n.endswith("-every.jsonl")] == [
        f"seed0-ep{k:05d}-every.jsonl" for k in range(1000, p.episodes + 1, 1000)
    ]
    assert len(names) == 2 + p.episodes // 1000
    # step records were kept only while they could still be needed
    assert kept == list(range(1, p.first_success + 1)) + [k for k in range(1000, p.episodes + 1, 1000) if k > p.first_success]


def test_saved_headers_match_the_run(run) -> None:
    trainer, rec, _ = run
    for path in rec.saved:
        replay = load_replay(path)
        h = replay.header
        assert h["seed"] == 0 and h["agent"] == "qlearning" and h["table_checksum"] == "ab" * 32
        assert h["tag"] in path.name and f"ep{h['episode']:05d}" in path.name
    first = load_replay(next(p for p in rec.saved if "first-success" in p.name))
    assert first.outcome["success"] and not first.header["greedy"]
    assert first.header["epsilon"] == LearnConfig().epsilon_for(trainer.progress.first_success)
    optimal = load_replay(next(p for p in rec.saved if "first-optimal" in p.name))
    assert optimal.header["greedy"] and optimal.outcome["success"]
    assert optimal.outcome["actions"] == trainer.optimum.least_actions
    assert optimal.outcome["return"] == trainer.optimum.best_return


def test_never_overwrites_an_existing_replay(run, tmp_path: Path) -> None:
    trainer, _, _ = run
    rec = recorder(tmp_path)
    test = trainer.test_episode(record=True)
    a = rec.save(test, "test", episode=42)
    b = rec.save(test, "test", episode=42)
    assert (a.name, b.name) == ("seed0-ep00042-test.jsonl", "seed0-ep00042-test-2.jsonl")
    before = a.read_bytes()
    with pytest.raises(UarmError, match="already exists"):
        rec.save(test, "test", path=a)
    assert a.read_bytes() == before and rec.saved == [a, b]


def test_greedy_test_defaults_to_the_last_wanted_episode(run, tmp_path: Path) -> None:
    trainer, _, _ = run
    rec = recorder(tmp_path)
    rec.wants(77, True)
    path = rec.save(trainer.test_episode(record=True), "test")
    assert path.name == "seed0-ep00077-test.jsonl"
    assert json.loads(path.read_text().splitlines()[0])["greedy"] is True


def test_refuses_unrecorded_episodes_and_unknown_tags(run, tmp_path: Path) -> None:
    trainer, _, _ = run
    rec = recorder(tmp_path)
    with pytest.raises(ValueError, match="record=True"):
        rec.save(trainer.test_episode(), "test")
    with pytest.raises(ValueError, match="unknown replay tag"):
        rec.save(trainer.test_episode(record=True), "best")


def test_a_replay_that_cannot_be_written_is_a_warning_not_the_end_of_the_run(run, tmp_path: Path, monkeypatch, capsys) -> None:
    """A first-success replay refused by its writer (here: the writer raises as a full
    disk would) once ended a 23-minute run with nothing saved; the observer warns."""
    import uarm_tui.replay.recorder as recorder_module

    trainer, _, _ = run
    rec = recorder(tmp_path)

    def full_disk(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(recorder_module, "save_replay", full_disk)
    first = trainer.test_episode(record=True)
    first = dataclasses.replace(first, episode=trainer.progress.first_success)
    assert first.success
    rec.on_episode(trainer, first)  # must not raise
    assert len(rec.failed) == 1 and "No space left" in rec.failed[0] and rec.saved == []
    assert "warning: a replay was not saved" in capsys.readouterr().err
    with pytest.raises(OSError):  # saving on request still says why it failed
        rec.after_episode(trainer, first)
