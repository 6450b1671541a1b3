"""results.csv and the sweep loop: resume, failures, Ctrl-C, torn lines, failed writes."""

from __future__ import annotations

import errno
import os
import signal

import pytest

import sweep_fakes
from cli_helpers import cli
from uarm_tui.errors import UarmError
from uarm_tui.sweep.engine import SweepLatch, run_sweep
from uarm_tui.sweep.executors import SerialExecutor
from uarm_tui.sweep.plan import expand
from uarm_tui.sweep.results import ResultsFile, columns, load_rows, read_results


class Flag:
    pressed = False


def grid(seeds="0-5", **learn):
    return expand({"sweep": {"agents": ["qlearning", "random"], "seeds": seeds}, "learn": learn}).runs


class Counting:
    """The fake task, counting the runs it was given."""

    def __init__(self, task=sweep_fakes.fake_task):
        self.task = task
        self.keys: list[str] = []

    def __call__(self, run):
        self.keys.append(run.key)
        return self.task(run)


def test_rows_hold_every_setting_and_figure(tmp_path):
    runs = grid("0-1", epsilon=[0.2, 0.4])
    result = run_sweep(runs, ResultsFile(tmp_path / "r.csv"), SerialExecutor(sweep_fakes.fake_task), Flag())
    assert (result.done, result.failed, result.skipped) == (8, 0, 0)
    rows = load_rows(tmp_path / "r.csv")
    assert [r["key"] for r in rows] == [r.key for r in runs]  # serial: grid order
    for run, row in zip(runs, rows):
        assert (row["agent"], row["seed"], row["epsilon"], row["scene"]) == (run.agent, run.seed, run.learn["epsilon"], "default")
        assert row["episodes"] == 100 + run.seed and row["table_checksum"] == f"{run.key}{run.agent}"
        assert row["first_optimal"] == (None if run.seed % 4 == 3 else 20 + run.seed + int(run.learn["epsilon"] * 100))
        assert row["stopped_by_rule"] is True and row["status"] == "ok" and row["error"] is None


def test_a_real_run_s_row_holds_every_summary_field(tmp_path):
    from uarm_tui.learn.run import run_headless
    from uarm_tui.sweep.worker import execute
    from uarm_tui.sim.factory import scene_from_mapping
    from uarm_tui.learn.config import learn_from_mapping

    (run,) = expand({"sweep": {"seeds": [3], "episodes": 4}}).runs
    outcome = execute(run)
    summary = run_headless(scene_from_mapping(run.scene), learn_from_mapping(run.learn), 3, budget=4).row()
    assert set(summary) - set(outcome.row) == set()  # no field of the summary is dropped
    for name, value in summary.items():
        if name != "wall_time":
            assert outcome.row[name] == value, name
    path = tmp_path / "r.csv"
    with ResultsFile(path) as rf:
        rf.append(outcome.row)
    (row,) = load_rows(path)
    assert {k: v for k, v in row.items() if k != "wall_time"} == {k: v for k, v in outcome.row.items() if k != "wall_time"}


def test_resume_runs_only_the_missing_keys(tmp_path):
    runs = grid()
    path = tmp_path / "r.csv"
    first = Counting()
    run_sweep(runs[:5], ResultsFile(path), SerialExecutor(first), Flag())
    assert first.keys == [r.key for r in runs[:5]]
    again = Counting()
    result = run_sweep(runs, ResultsFile(path), SerialExecutor(again), Flag())
    assert again.keys == [r.key for r in runs[5:]] and result.skipped == 5 and result.done == len(runs) - 5
    assert sorted(r["key"] for r in load_rows(path)) == sorted(r.key for r in runs)
    nothing = Counting()
    assert run_sweep(runs, ResultsFile(path), SerialExecutor(nothing), Flag()).done == 0 and nothing.keys == []


def test_a_failing_run_is_recorded_and_the_rest_finish(tmp_path):
    runs = grid("12-14")
    path = tmp_path / "r.csv"
    result = run_sweep(runs, ResultsFile(path), SerialExecutor(sweep_fakes.fake_task), Flag())
    assert (result.done, result.failed) == (6, 2)
    rows = {r["key"]: r for r in load_rows(path)}
    for run in runs:
        row = rows[run.key]
        if run.seed == sweep_fakes.FAIL_SEED:
            assert row["status"] == "error" and row["error"] == "ValueError: seed 13 is unlucky"
            assert row["episodes"] is None and row["agent"] == run.agent
        else:
            assert row["status"] == "ok" and row["episodes"] == 100 + run.seed
    # failed runs are not redone unless asked, then they are
    again = Counting()
    run_sweep(runs, ResultsFile(path), SerialExecutor(again), Flag())
    assert again.keys == []
    retry = Counting()
    rf = ResultsFile(path, drop_failed=True)
    assert rf.dropped == 2
    run_sweep(runs, rf, SerialExecutor(retry), Flag())
    assert sorted(retry.keys) == sorted(r.key for r in runs if r.seed == sweep_fakes.FAIL_SEED)
    assert len(load_rows(path)) == 6


def test_ctrl_c_stops_dispatching_and_keeps_every_finished_row(tmp_path):
    runs = grid("0-9")
    path = tmp_path / "r.csv"

    def interrupting(run):
        if run.key == runs[3].key:
            os.kill(os.getpid(), signal.SIGINT)  # a real Ctrl-C, while this run executes
        return sweep_fakes.fake_task(run)

    with SweepLatch(quiet=True) as stop:
        result = run_sweep(runs, ResultsFile(path), SerialExecutor(interrupting), stop)
    assert result.interrupted and result.done == 4 and result.remaining == len(runs) - 4
    assert [r["key"] for r in load_rows(path)] == [r.key for r in runs[:4]]  # the running one finished too
    assert path.read_bytes().endswith(b"\n")


def test_a_second_ctrl_c_cancels_the_running_run_and_keeps_the_rest(tmp_path):
    runs = grid("0-9")
    path = tmp_path / "r.csv"

    def interrupting_twice(run):
        if run.key == runs[2].key:
            os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)
        return sweep_fakes.fake_task(run)

    with pytest.raises(KeyboardInterrupt), SweepLatch(quiet=True) as stop:
        run_sweep(runs, ResultsFile(path), SerialExecutor(interrupting_twice), stop)
    assert [r["key"] for r in load_rows(path)] == [r.key for r in runs[:2]]


def test_a_torn_last_line_is_refused_or_repaired_never_read(tmp_path):
    runs = grid("0-2")
    path = tmp_path / "r.csv"
    run_sweep(runs, ResultsFile(path), SerialExecutor(sweep_fakes.fake_task), Flag())
    whole = path.read_bytes()
    lines = whole.split(b"\n")
    torn = b"\n".join(lines[:-2]) + b"\n" + lines[-2][: len(lines[-2]) // 2]  # the last row cut in half
    path.write_bytes(torn)
    contents = read_results(path, columns())
    assert contents.torn_line == len(runs) + 1 and len(contents.rows) == len(runs) - 1
    with pytest.raises(UarmError, match=f"line {len(runs) + 1} is incomplete.*--repair"):
        ResultsFile(path)
    with pytest.raises(UarmError, match="incomplete.*sweep with --repair"):
        load_rows(path)
    rc, out, err = cli("sweep", "--report", str(path))
    assert rc == 2 and "incomplete" in err and err.count("\n") == 1
    assert path.read_bytes() == torn  # refusing changes nothing
    repaired = ResultsFile(path, repair=True)
    assert repaired.repaired == len(runs) + 1 and runs[-1].key not in repaired.keys
    redo = Counting()
    run_sweep(runs, repaired, SerialExecutor(redo), Flag())
    assert redo.keys == [runs[-1].key]
    assert path.read_bytes() == whole  # the same file as a sweep never torn


@pytest.mark.parametrize(
    "damage, words",
    [
        (lambda b: b.replace(b"key,status", b"kay,status", 1), "not a sweep results file"),
        (lambda b: b.replace(b",wall_time", b",wall_time,extra", 1), "columns differ"),
        (lambda b: b + b.split(b"\n")[1] + b"\n", "repeats the run of line 2"),
        (lambda b: b + b"abc,ok\n", "line 8 has 2 fields"),
        (lambda b: b"\xff\xfe" + b, "not UTF-8"),
        (lambda b: b"", "no complete header"),
    ],
)
def test_a_damaged_results_file_is_refused_in_one_line(tmp_path, damage, words):
    path = tmp_path / "r.csv"
    run_sweep(grid("0-2"), ResultsFile(path), SerialExecutor(sweep_fakes.fake_task), Flag())
    path.write_bytes(damage(path.read_bytes()))
    with pytest.raises(UarmError, match=words):
        ResultsFile(path)


def test_a_failed_append_leaves_no_half_row(tmp_path, monkeypatch):
    runs = grid("0-3")
    path = tmp_path / "r.csv"
    real_write = os.write
    calls = {"n": 0}

    def full_disk(fd, data):
        calls["n"] += 1
        if calls["n"] == 3:  # the third row: half of it is written, then the disk is full
            real_write(fd, bytes(data[: len(data) // 2]))
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", full_disk)
    with pytest.raises(UarmError, match="no space left on device"):
        run_sweep(runs, ResultsFile(path), SerialExecutor(sweep_fakes.fake_task), Flag())
    monkeypatch.undo()
    contents = read_results(path, columns())
    assert contents.torn_line is None and [r["key"] for r in contents.rows] == [r.key for r in runs[:2]]


def test_two_sweeps_cannot_append_to_one_file(tmp_path):
    path = tmp_path / "r.csv"
    with ResultsFile(path):
        with pytest.raises(UarmError, match="another sweep is writing"):
            with ResultsFile(path):
                pass


def test_the_command_resumes_and_keep_tables_saves_each_run(tmp_path):
    sweep = tmp_path / "tiny.toml"
    sweep.write_text('[sweep]\nseeds = "0-1"\nepisodes = 5\n')
    out, tables = tmp_path / "out", tmp_path / "tables"
    rc, stdout, err = cli("sweep", str(sweep), "--out", str(out), "--workers", "1", "--keep-tables", str(tables), "--json")
    assert rc == 0, err
    import json

    summary = json.loads(stdout)
    assert (summary["done"], summary["failed"], summary["already_done"]) == (2, 0, 0)
    rows = load_rows(out / "results.csv")
    assert {r["episodes"] for r in rows} == {5} and {r["stop_reason"] for r in rows} == {"episode_budget"}
    saved = sorted(p.name for p in tables.iterdir())
    assert len([n for n in saved if n.endswith(".npz")]) == 2 and len([n for n in saved if n.endswith(".episodes.csv")]) == 2
    rc, stdout, err = cli("sweep", str(sweep), "--out", str(out), "--workers", "1", "--json")
    assert rc == 0 and json.loads(stdout)["already_done"] == 2 and json.loads(stdout)["done"] == 0


def test_ctrl_c_during_the_command_exits_130_and_the_rerun_finishes(tmp_path):
    sweep = tmp_path / "six.toml"
    sweep.write_text('[sweep]\nseeds = "0-5"\nepisodes = 3\n')
    out = tmp_path / "out"
    results = out / "results.csv"

    presser = sweep_fakes.ctrl_c_after_first_row(results)
    rc, stdout, err = cli("sweep", str(sweep), "--out", str(out), "--workers", "1")
    presser.join()
    assert rc == 130, err
    assert "Ctrl-C: dispatching no new runs" in err and "the same command resumes" in err
    kept = load_rows(results)
    assert 1 <= len(kept) < 6 and all(r["status"] == "ok" for r in kept)
    rc, stdout, err = cli("sweep", str(sweep), "--out", str(out), "--workers", "1")
    assert rc == 0, err
    assert f"{len(kept)} were already there" in stdout
    assert sorted(r["seed"] for r in load_rows(results)) == list(range(6))


def test_text_columns_stay_text_even_when_they_look_like_numbers(tmp_path):
    import dataclasses

    from uarm_tui.sweep.results import row_for

    run = expand({}).runs[0]
    odd = dataclasses.replace(run, key="1234567890123456", scene_name="1e5")
    path = tmp_path / "r.csv"
    with ResultsFile(path) as rf:
        rf.append(row_for(odd, {"table_checksum": "0042", "episodes": 7, "stop_reason": "max_episodes"}, None, 0.5))
    (row,) = load_rows(path)
    assert (row["key"], row["scene"], row["table_checksum"], row["episodes"], row["wall_time"]) == (
        "1234567890123456", "1e5", "0042", 7, 0.5)


@pytest.mark.parametrize("flag", ["--retry-failed", "--repair"])
def test_a_second_sweep_rewriting_the_file_is_refused_and_the_running_sweep_keeps_every_row(tmp_path, flag):
    from uarm_tui.sweep.plan import load_plan

    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nseeds = "10-16"\n')  # seed 13 fails: --retry-failed has a row to drop
    out = tmp_path / "out"
    path = out / "results.csv"
    runs = load_plan(sweep).runs
    second = {}

    def meanwhile(run):  # while the first sweep runs its 5th run, a second sweep starts on its file
        if run.key == runs[4].key:
            second["result"] = cli("sweep", str(sweep), "--out", str(out), "--workers", "1", flag)
        return sweep_fakes.fake_task(run)

    out.mkdir()
    result = run_sweep(runs, ResultsFile(path), SerialExecutor(meanwhile), Flag())
    rc, stdout, err = second["result"]
    assert rc == 2 and stdout == "" and err.count("\n") == 1 and "another sweep is writing this results file" in err, err
    assert result.done == len(runs)
    assert sorted(r["key"] for r in load_rows(path)) == sorted(r.key for r in runs)  # every row of the running sweep


def test_the_lock_follows_the_file_when_a_rewrite_replaces_it(tmp_path):
    path = tmp_path / "r.csv"
    run_sweep(grid("12-14"), ResultsFile(path), SerialExecutor(sweep_fakes.fake_task), Flag())
    with ResultsFile(path, drop_failed=True) as rf:  # rewritten: a new file, locked before the old one is let go
        assert rf.dropped == 2
        with pytest.raises(UarmError, match="another sweep is writing"):
            ResultsFile(path)
    ResultsFile(path).close()  # released at the end


def _without_column(data: bytes, name: str) -> bytes:
    import csv
    import io

    rows = list(csv.reader(io.StringIO(data.decode())))
    drop = rows[0].index(name)
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([r[:drop] + r[drop + 1:] for r in rows])
    return out.getvalue().encode()


@pytest.mark.parametrize("damage", [
    lambda b: _without_column(b, "first_optimal"),
    lambda b: b.replace(b",first_optimal,", b",first_opt\x00imal,", 1),
    lambda b: _without_column(b, "actors"),  # a file with the actor columns but one
], ids=["a-column-removed", "a-nul-in-the-header", "an-actor-column-removed"])
def test_the_report_and_the_dry_run_refuse_columns_a_sweep_refuses_with_the_same_line(tmp_path, damage):
    """Before, --report and --dry-run read such a file and printed wrong figures
    (first_optimal removed: "first optimal 0/4 never" for 3/4) with exit 0."""
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nseeds = "0-3"\nepisodes = 3\n')
    out = tmp_path / "out"
    path = out / "results.csv"
    out.mkdir()
    runs = expand({"sweep": {"seeds": "0-3"}, "learn": {"actors": [1, 2]}}).runs  # a file with the actor columns
    run_sweep(runs, ResultsFile(path, actors=True), SerialExecutor(sweep_fakes.fake_task), Flag())
    path.write_bytes(damage(path.read_bytes()))
    damaged = path.read_bytes()
    refusals = [cli("sweep", str(sweep), "--out", str(out), "--workers", "1"),
                cli("sweep", str(sweep), "--out", str(out), "--dry-run"),
                cli("sweep", "--report", str(path))]
    for rc, stdout, err in refusals:
        assert rc == 2 and stdout == "" and err.count("\n") == 1 and str(path) in err and "columns differ" in err, err
    assert len({err for _, _, err in refusals}) == 1  # the same line from all three
    with pytest.raises(UarmError, match="columns differ"):
        load_rows(path)
    assert path.read_bytes() == damaged  # refusing changes nothing


def test_the_dry_run_of_actor_runs_refuses_a_file_without_actor_columns_as_the_sweep_does(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nseeds = "0-1"\nepisodes = 3\n[learn]\nactors = 2\n')
    out = tmp_path / "out"
    out.mkdir()
    run_sweep(grid("0-1"), ResultsFile(out / "results.csv"), SerialExecutor(sweep_fakes.fake_task), Flag())
    sweep_rc, _, sweep_err = cli("sweep", str(sweep), "--out", str(out), "--workers", "1")
    dry_rc, dry_out, dry_err = cli("sweep", str(sweep), "--out", str(out), "--dry-run")
    assert sweep_rc == dry_rc == 2 and dry_out == "" and "no columns for the parallel-actor settings" in dry_err
    assert dry_err == sweep_err
    rc, _, err = cli("sweep", "--report", str(out / "results.csv"))  # the report takes either header
    assert rc == 0, err
