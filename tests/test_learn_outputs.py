"""``learn.outputs``: where a run's files go, and committing them together (or not at all)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import EpisodeResult
from uarm_tui.learn.outputs import RunOutputs, leftovers, plan_outputs
from uarm_tui.learn.qtable import QTable
from uarm_tui.learn.storage import load_table, make_manifest
from uarm_tui.learn.run_state import Progress
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import space_sizes
from learn_fakes import FakeRun


def episodes(run: FakeRun, outputs: RunOutputs, n: int) -> None:
    for k in range(1, n + 1):
        run.progress = dataclasses.replace(run.progress, episodes=k, steps=run.progress.steps + 3)
        outputs.on_episode(run, EpisodeResult(k, False, -3.0, 3, 1, 0.5, 8, False))


def fake_run() -> FakeRun:
    return FakeRun(None, QTable(*space_sizes(SceneConfig())), LearnConfig(), Progress())


def manifest(run: FakeRun) -> dict:
    return make_manifest(SceneConfig(), run.learn, 0, "qlearning", dataclasses.asdict(run.progress), None)


def test_a_chosen_name_that_exists_is_refused_and_a_default_one_moves_on(tmp_path):
    first = plan_outputs(tmp_path, "run", chosen=True, force=False)
    assert first.table == tmp_path / "run.npz"
    first.csv.write_text("taken")  # any one of the files takes the name
    first.release()  # (the run is over)
    with pytest.raises(UarmError, match="already exists") as err:
        plan_outputs(tmp_path, "run", chosen=True, force=False)
    assert str(first.csv) in str(err.value)
    moved = plan_outputs(tmp_path, "run", chosen=False, force=False)
    assert moved.table == tmp_path / "run-2.npz" and moved.passed_over == f"{tmp_path}/run.npz exists (kept)"
    moved.release()
    forced = plan_outputs(tmp_path, "run", chosen=True, force=True)
    assert forced.table == tmp_path / "run.npz"
    forced.release()
    (tmp_path / "odd.log").mkdir()
    with pytest.raises(UarmError, match="is a directory"):
        plan_outputs(tmp_path, "odd", chosen=True, force=True)


def test_the_files_appear_together_only_on_commit(tmp_path):
    paths = plan_outputs(tmp_path, "run", chosen=True, force=False)
    run = fake_run()
    outputs = RunOutputs(paths)
    episodes(run, outputs, 4)
    assert not any(p.exists() for p in (paths.table, paths.csv, paths.log))  # streamed under temporary names
    assert leftovers(paths)  # which a crash would leave: pointed out
    outputs.commit(run.values, manifest(run), None)
    assert all(p.is_file() for p in (paths.table, paths.csv, paths.log))
    assert not paths.optimum.exists()  # not asked for
    rows = paths.csv.read_text().splitlines()
    assert len(rows) == 1 + 4  # the header, one row per episode
    assert load_table(paths.table).progress["episodes"] == 4
    assert leftovers(paths) == []


def test_an_aborted_run_leaves_nothing(tmp_path):
    paths = plan_outputs(tmp_path, "run", chosen=True, force=False)
    run = fake_run()
    outputs = RunOutputs(paths)
    episodes(run, outputs, 2)
    outputs.abort()
    paths.release()
    assert sorted(p.name for p in Path(tmp_path).iterdir()) == []  # the name's lock file included


def test_a_table_that_cannot_be_written_commits_nothing(tmp_path, monkeypatch):
    """The slow part (writing every file) comes before any rename: when it fails,
    the earlier run's files stay as they were and no temporary file is left."""
    import uarm_tui.learn.outputs as outputs_module

    paths = plan_outputs(tmp_path, "run", chosen=True, force=False)
    for p in (paths.table, paths.csv, paths.log):
        p.write_text("earlier")
    paths.release()
    paths = plan_outputs(tmp_path, "run", chosen=True, force=True)
    run = fake_run()
    outputs = RunOutputs(paths)
    episodes(run, outputs, 2)

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs_module, "prepare_table", disk_full)
    with pytest.raises(OSError, match="No space"):
        outputs.commit(run.values, manifest(run), None)
    assert [p.read_text() for p in (paths.table, paths.csv, paths.log)] == ["earlier"] * 3
    assert leftovers(paths) == []
