"""Parallel actors in ``sweep`` and ``compare``: an ``actors`` axis and the actor flags;
the rows are the same in this process and on a pool, and each is the row of the same
run trained on its own (``run_headless``); a results file without actors keeps the
columns it had before actors existed; a file without the actor columns refuses runs
that have actors, in one line."""

from __future__ import annotations

import argparse
import json

from cli_helpers import cli
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import run_headless
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sweep.executors import PoolExecutor, SerialExecutor, run_cpus
from uarm_tui.sweep.plan import expand
from uarm_tui.sweep.results import ACTOR_SETTINGS, columns, learn_columns, load_rows

BUDGET = 150
PLAIN_SWEEP = f"""
[sweep]
agents = ["qlearning"]
seeds = "0-1"
episodes = {BUDGET}
[learn]
max_episodes = {BUDGET}
min_episodes = {BUDGET}
"""
AXIS_SWEEP = PLAIN_SWEEP.replace("[learn]\n", "[learn]\nactors = [1, 2]\n")


def header(path) -> list[str]:
    return path.read_text().split("\n", 1)[0].split(",")


def rows_without_wall_time(path):
    return sorted(({k: v for k, v in r.items() if k != "wall_time"} for r in load_rows(path)), key=lambda r: r["key"])


def sweep(tmp_path, text: str, out: str, *flags: str) -> tuple[int, str, str]:
    file = tmp_path / f"{out}.toml"
    file.write_text(text)
    return cli("sweep", str(file), "--out", str(tmp_path / out), "--json", *flags)


def test_a_sweep_without_actors_keeps_the_columns_of_before_actors(tmp_path):
    rc, out, err = sweep(tmp_path, PLAIN_SWEEP, "plain", "--workers", "1")
    assert rc == 0, err
    names = header(tmp_path / "plain" / "results.csv")
    assert not set(ACTOR_SETTINGS) & set(names), names
    every_setting = [f for f in learn_columns() if f not in ACTOR_SETTINGS]
    assert names[7:7 + len(every_setting)] == every_setting and names == list(columns())


def test_an_actors_axis_gives_the_rows_of_each_run_alone_in_this_process_and_on_a_pool(tmp_path):
    results = {}
    for name, flags in {"serial": ["--workers", "1"], "pool": ["--workers", "2"]}.items():
        rc, out, err = sweep(tmp_path, AXIS_SWEEP, name, *flags)
        assert rc == 0, err
        assert json.loads(out)["done"] == 4
        results[name] = rows_without_wall_time(tmp_path / name / "results.csv")
    assert results["pool"] == results["serial"]
    assert {r["actors"] for r in results["serial"]} == {None, 2}  # 1 is the default: an empty cell, as every default
    for row in results["serial"]:
        actors = row["actors"] or 1
        alone = run_headless(SceneConfig(), LearnConfig(actors=actors, min_episodes=BUDGET, max_episodes=BUDGET), row["seed"], budget=BUDGET)
        assert (row["table_checksum"], row["episodes"]) == (alone.table_checksum, alone.episodes), row
    # actors = 1 is the serial run: the same key, so the same run, as in a sweep that never names actors
    plain = {(r.seed, r.key) for r in expand({"sweep": {"seeds": "0-1", "episodes": BUDGET},
                                              "learn": {"max_episodes": BUDGET, "min_episodes": BUDGET}}).runs}
    assert plain == {(r["seed"], r["key"]) for r in results["serial"] if r["actors"] is None}


def test_the_actor_flags_apply_to_every_run_of_the_sweep_file(tmp_path):
    rc, out, err = sweep(tmp_path, PLAIN_SWEEP, "flags", "--workers", "1", "--actors", "2", "--publish-every", "4", "--actor-epsilon", "ape-x")
    assert rc == 0, err
    rows = load_rows(tmp_path / "flags" / "results.csv")
    assert [(r["actors"], r["publish_every"], r["actor_epsilon"]) for r in rows] == [(2, 4, "ape-x")] * 2
    rc, _, err = sweep(tmp_path, PLAIN_SWEEP, "bad", "--actors", "65")
    assert rc == 2 and "--actors: must be in [1, 64], got 65" in err


def test_a_results_file_without_actor_columns_refuses_runs_with_actors_and_the_other_way_round_works(tmp_path):
    rc, _, err = sweep(tmp_path, PLAIN_SWEEP, "mixed", "--workers", "1")
    assert rc == 0, err
    before = (tmp_path / "mixed" / "results.csv").read_bytes()
    rc, _, err = sweep(tmp_path, AXIS_SWEEP, "mixed", "--workers", "1")
    assert rc == 2 and "has no columns for the parallel-actor settings" in err and err.count("\n") == 1, err
    assert (tmp_path / "mixed" / "results.csv").read_bytes() == before  # nothing written
    rc, _, err = sweep(tmp_path, AXIS_SWEEP, "actors-first", "--workers", "1")
    assert rc == 0, err
    rc, out, err = sweep(tmp_path, PLAIN_SWEEP.replace('"0-1"', '"0-2"'), "actors-first", "--workers", "1")
    assert rc == 0, err
    assert json.loads(out)["already_done"] == 2  # seeds 0-1 without actors were the axis's actors = 1 runs
    assert header(tmp_path / "actors-first" / "results.csv") == list(columns(True))
    assert len(load_rows(tmp_path / "actors-first" / "results.csv")) == 5


def test_compare_with_actors_races_runs_that_have_them(tmp_path):
    rc, out, err = cli("compare", "--agents", "qlearning,sarsa", "--seeds", "0", "--episodes", str(BUDGET), "--actors", "2",
                       "--workers", "1", "--out", str(tmp_path / "race"), "--json")
    assert rc == 0, err
    assert json.loads(out)["learn"]["actors"] == 2
    for row in load_rows(tmp_path / "race" / "compare.csv"):
        alone = run_headless(SceneConfig(), LearnConfig(actors=2), 0, row["agent"], budget=BUDGET)
        assert row["actors"] == 2 and row["table_checksum"] == alone.table_checksum, row


def test_runs_with_actors_get_their_cores(monkeypatch):
    from uarm_tui.commands import sweep as sweep_command

    monkeypatch.setattr(sweep_command, "default_workers", lambda: 4)
    args = argparse.Namespace(workers=None, ray=None)
    assert isinstance(sweep_command.make_executor(args, 10, 1), PoolExecutor) and sweep_command.make_executor(args, 10, 1).workers == 4
    assert sweep_command.make_executor(args, 10, 2).workers == 2
    assert isinstance(sweep_command.make_executor(args, 10, 4), SerialExecutor)
    assert sweep_command.make_executor(argparse.Namespace(workers=3, ray=None), 10, 4).workers == 3  # asked for: as asked
    runs = expand({"learn": {"actors": [1, 3]}}).runs
    assert sweep_command.most_actors(runs) == 3 and sorted(run_cpus(r) for r in runs) == [1, 3]
