"""Episode CSV and run log: streamed to temporary files, committed or dropped as a whole."""

from __future__ import annotations

import logging

import pytest

from uarm_tui.atomic import is_temporary
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import EpisodeResult
from uarm_tui.learn.episode_log import CSV_HEADER, RunFiles, copy_csv_rows, csv_path, csv_row, log_path, trace_updates
from uarm_tui.learn.run_state import Progress
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState


def _result(k: int, success: bool = False) -> EpisodeResult:
    return EpisodeResult(k, success, 12.0 if success else -3.5, 5, 1, 0.3 - (k - 1) * 3e-5, 7 if success else 2, False)


def _temporaries(d):
    return [p for p in d.iterdir() if is_temporary(p)]


def test_csv_row_is_plain_deterministic_text():
    assert csv_row(_result(1)) == "1,0,-3.5,5,1,0.3,2\n"
    assert csv_row(_result(3, True)) == "3,1,12,5,1,0.29994,7\n"


def test_nothing_appears_under_the_real_names_until_commit(tmp_path):
    rec = RunFiles(tmp_path / "a.episodes.csv", tmp_path / "a.log")
    progress = Progress()
    for k in range(1, 4):
        progress.episodes = k
        rec.episode(_result(k), progress)
    rec.logger.info("hello")
    assert not (tmp_path / "a.episodes.csv").exists() and not (tmp_path / "a.log").exists()
    assert len(_temporaries(tmp_path)) == 2
    rec.commit()
    assert (tmp_path / "a.episodes.csv").read_text() == CSV_HEADER + "".join(csv_row(_result(k)) for k in (1, 2, 3))
    assert "INFO hello" in (tmp_path / "a.log").read_text()
    assert not _temporaries(tmp_path)


def test_abort_leaves_old_files_untouched(tmp_path):
    (tmp_path / "a.episodes.csv").write_text("old")
    rec = RunFiles(tmp_path / "a.episodes.csv", tmp_path / "a.log")
    rec.episode(_result(1), Progress(episodes=1))
    rec.abort()
    assert (tmp_path / "a.episodes.csv").read_text() == "old"
    assert not (tmp_path / "a.log").exists()
    assert not _temporaries(tmp_path)


def _write_csv(path, episodes):
    path.write_text(CSV_HEADER + "".join(csv_row(_result(k)) for k in episodes))


def test_resume_continues_the_previous_csv_and_log(tmp_path):
    old_table = tmp_path / "old.npz"
    _write_csv(csv_path(old_table), range(1, 6))
    log_path(old_table).write_text("earlier run\n")
    rec = RunFiles(tmp_path / "new.episodes.csv", tmp_path / "new.log", previous_table=old_table, episodes_before=5)
    rec.episode(_result(6), Progress(episodes=6))
    rec.commit()
    assert (tmp_path / "new.episodes.csv").read_text() == CSV_HEADER + "".join(csv_row(_result(k)) for k in range(1, 7))
    assert (tmp_path / "new.log").read_text().startswith("earlier run\n")


def test_rows_beyond_the_table_are_dropped(tmp_path):
    path = tmp_path / "x.episodes.csv"
    _write_csv(path, range(1, 11))
    rows = []
    assert copy_csv_rows(path, 7, rows.append) == 7
    assert rows[-1].startswith("7,")


@pytest.mark.parametrize(
    "text, words",
    [
        ("episode,reward\n1,2\n", ("line 1", "header")),
        (CSV_HEADER + "1,0,-1,1,0,0.3,8\n3,0,-1,1,0,0.3,8\n", ("line 3", "does not follow")),
        (CSV_HEADER + "1,0,-1\n", ("line 2",)),
        (CSV_HEADER + "1,0,-1,1,0,0.3,8\n", ("up to episode 1", "5 episodes")),
    ],
)
def test_inconsistent_previous_csv_is_named(tmp_path, text, words):
    path = tmp_path / "x.episodes.csv"
    path.write_text(text)
    with pytest.raises(UarmError) as info:
        copy_csv_rows(path, 5, lambda line: None)
    assert str(info.value).startswith(str(path))
    for w in words:
        assert w in str(info.value)


def test_debug_level_logs_every_q_update_and_info_does_not(tmp_path):
    texts = {}
    for level in (logging.INFO, logging.DEBUG):
        name = logging.getLevelName(level).lower()
        rec = RunFiles(tmp_path / f"{name}.episodes.csv", tmp_path / f"{name}.log", level)
        trainer = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 1))
        if rec.log.debug:
            trace_updates(trainer.learner, rec.logger)
        for r in trainer.episodes(budget=20):
            rec.episode(r, trainer.progress)
        rec.commit()
        texts[name] = (tmp_path / f"{name}.log").read_text()
        steps = trainer.progress.steps
    assert "update Q[" not in texts["info"]
    assert texts["debug"].count("update Q[") == steps
    # tracing only observes: the CSVs of both runs are identical
    assert (tmp_path / "info.episodes.csv").read_bytes() == (tmp_path / "debug.episodes.csv").read_bytes()


def test_traced_updates_change_nothing():
    plain = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 2))
    traced = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 2))
    trace_updates(traced.learner, logging.Logger("quiet", logging.CRITICAL))
    a = [r for r in plain.episodes(budget=30)]
    b = [r for r in traced.episodes(budget=30)]
    assert a == b and plain.values == traced.values
