"""The sweep report: grouping, medians and seeded bootstrap intervals."""

from __future__ import annotations

import json
import re
import math
import random
import statistics

import numpy as np
import pytest

import sweep_fakes
from cli_helpers import cli
from uarm_tui.sweep.engine import run_sweep
from uarm_tui.sweep.executors import SerialExecutor
from uarm_tui.sweep.plan import expand
from uarm_tui.sweep.report import bootstrap_median, group_report
from uarm_tui.sweep.results import ResultsFile, load_rows


class Flag:
    pressed = False


def test_bootstrap_median_is_the_median_with_an_interval_around_it():
    values = [float(v) for v in range(1, 21)] + [1000.0]
    est = bootstrap_median(values, np.random.default_rng(0))
    assert est.median == 11.0 and est.n == 21
    assert 1.0 <= est.ci_low < 11.0 < est.ci_high <= 1000.0
    # the interval is of the median: the outlier cannot drag it (it would need 11 of 21 draws)
    assert est.ci_high <= 20.0
    same = bootstrap_median(values, np.random.default_rng(0))
    assert same == est  # seeded: the same every time
    assert bootstrap_median([7.0] * 9, np.random.default_rng(1)).to_dict() == {"n": 9, "reached": 9, "median": 7.0, "ci_low": 7.0, "ci_high": 7.0}
    assert bootstrap_median([5.0], np.random.default_rng(1)).ci_low == 5.0
    assert bootstrap_median([], np.random.default_rng(1)) is None


def test_bootstrap_interval_matches_a_plain_resampling_loop():
    values = [3.0, 9.0, 4.0, 8.0, 1.0, 6.0, 7.0]
    rng = np.random.default_rng(42)
    est = bootstrap_median(values, rng, resamples=500)
    # the same generator stream over the sorted values, reduced one resample at a time,
    # and the order statistics at 2.5 % and 97.5 % (the smallest with that share at or below it)
    ordered = sorted(values)
    check = np.random.default_rng(42)
    idx = check.integers(0, len(values), size=(500, len(values)))
    medians = sorted(statistics.median([ordered[i] for i in row]) for row in idx)
    assert est.ci_low == medians[math.ceil(0.025 * 500) - 1]
    assert est.ci_high == medians[math.ceil(0.975 * 500) - 1]


def make_results(tmp_path):
    runs = expand({"sweep": {"agents": ["qlearning", "random"], "seeds": "10-17"}, "learn": {"epsilon": [0.2, 0.4]}}).runs
    path = tmp_path / "results.csv"
    run_sweep(runs, ResultsFile(path), SerialExecutor(sweep_fakes.fake_task), Flag())
    return runs, path


def test_groups_their_counts_and_medians(tmp_path):
    runs, path = make_results(tmp_path)
    report = group_report(load_rows(path), ("agent", "epsilon"))
    assert [tuple(e["group"].values()) for e in report] == [("qlearning", 0.2), ("qlearning", 0.4), ("random", 0.2), ("random", 0.4)]
    for entry in report:
        eps = entry["group"]["epsilon"]
        ok_seeds = [s for s in range(10, 18) if s != sweep_fakes.FAIL_SEED]
        assert entry["runs"] == 8 and entry["failed"] == 1
        optimal = [20 + s + int(eps * 100) if s % 4 != 3 else math.inf for s in ok_seeds]  # never: infinite
        assert entry["reached_optimum"] == sum(math.isfinite(v) for v in optimal) == 5
        assert entry["figures"]["first_optimal"]["median"] == statistics.median(optimal)
        assert entry["figures"]["first_optimal"]["n"] == len(ok_seeds) and entry["figures"]["first_optimal"]["reached"] == 5
        assert entry["figures"]["episodes"]["median"] == statistics.median(100 + s for s in ok_seeds)


def test_the_report_command_table_and_json(tmp_path):
    runs, path = make_results(tmp_path)
    rc, out, err = cli("sweep", "--report", str(path), "--by", "agent", "--json")
    assert rc == 0, err
    data = json.loads(out)
    assert data["by"] == ["agent"] and [g["group"] for g in data["groups"]] == [{"agent": "qlearning"}, {"agent": "random"}]
    q = data["groups"][0]
    assert q["runs"] == 16 and q["failed"] == 2
    rc, table, err = cli("sweep", "--report", str(path))  # default: by every varying setting (agent, epsilon)
    assert rc == 0 and "epsilon" in table and "qlearning" in table and "first optimal" in table
    rc2, again, _ = cli("sweep", "--report", str(path))
    assert again == table  # a seeded bootstrap: the same report every time
    rc, out, err = cli("sweep", "--report", str(path), "--by", "agnet")
    assert rc == 2 and "unknown column 'agnet'" in err and err.count("\n") == 1 and err.count("--by") == 1, err
    rc, out, err = cli("sweep", "--report", str(tmp_path / "none.csv"))
    assert rc == 2 and "no such file" in err


def test_never_counts_above_every_finite_value_and_the_median_may_be_never():
    # an independent reference: numpy's median with "never" as infinity
    finite = [float(v) for v in (40, 10, 30, 20, 50)]
    for nevers in range(0, 8):
        values = finite + [math.inf] * nevers
        est = bootstrap_median(values, np.random.default_rng(3), resamples=300)
        assert est.median == np.median(np.array(values)) and est.reached == 5 and est.n == len(values)
        assert not any(math.isnan(v) for v in (est.median, est.ci_low, est.ci_high))
        assert est.ci_low <= est.median <= est.ci_high
    assert bootstrap_median([10.0, 20.0, math.inf], np.random.default_rng(0)).median == 20.0  # not 15: never counts
    est = bootstrap_median([10.0, math.inf, math.inf], np.random.default_rng(0)).to_dict()
    assert est["median"] == "never" and est["ci_high"] == "never" and est["reached"] == 1


def test_the_double_q_race_median_counts_its_never_runs():
    """The brief's race: ``compare --agents double-q --seeds 0-29`` (first_optimal per seed, from
    its compare.csv; None: never). The 25 that reached it have a median of 3,894; counting the 5
    others as never, it is 3,992, as bench/bench_learners.py prints."""
    per_seed = [763, 1924, 8173, 3125, 4100, None, 2047, None, None, 2025, 3966, 4018, 3894, 9143, 4220,
                6386, 2272, 1415, 6420, 6239, 4103, 3802, 6228, 2864, 1409, None, 3755, 3909, 3476, None]
    rows = [{"status": "ok", "agent": "double-q", "first_optimal": v} for v in per_seed]
    (entry,) = group_report(rows, ("agent",), figures=("first_optimal",))
    est = entry["figures"]["first_optimal"]
    reference = np.median([np.inf if v is None else float(v) for v in per_seed])
    assert est["median"] == reference == 3992.0
    assert statistics.median(v for v in per_seed if v is not None) == 3894  # what leaving them out gave
    assert (est["n"], est["reached"]) == (30, 25)


def test_the_report_does_not_depend_on_the_order_of_the_rows(tmp_path):
    runs, path = make_results(tmp_path)
    lines = path.read_bytes().split(b"\n")
    header, body = lines[0], [line for line in lines[1:] if line]
    outputs = {}
    shuffled = body[:]
    random.Random(5).shuffle(shuffled)
    for name, order in (("a", body), ("b", body[::-1]), ("c", shuffled)):  # names of one length: one table width
        other = tmp_path / name / "results.csv"
        other.parent.mkdir()
        other.write_bytes(b"\n".join([header, *order]) + b"\n")
        for flags in ((), ("--json",), ("--by", "agent")):
            rc, out, err = cli("sweep", "--report", str(other), *flags)
            assert rc == 0, err
            outputs.setdefault(flags, set()).add(out.replace(str(other), "RESULTS"))
    assert all(len(texts) == 1 for texts in outputs.values())  # byte for byte


def test_json_numbers_are_rounded_for_people(tmp_path):
    from uarm_tui.sweep.worker import Outcome

    def noisy(run):  # wall times with float noise, as real ones have
        outcome = sweep_fakes.fake_task(run)
        return Outcome({**outcome.row, "wall_time": 0.1 + 0.2 + run.seed / 3})

    runs = expand({"sweep": {"seeds": "0-4"}}).runs
    path = tmp_path / "results.csv"
    run_sweep(runs, ResultsFile(path), SerialExecutor(noisy), Flag())
    rc, out, err = cli("sweep", "--report", str(path), "--json")
    assert rc == 0, err
    numbers = re.findall(r"-?\d+\.\d+(?:e-?\d+)?", out)
    assert numbers and all(len(n.lstrip("-").split("e")[0].replace(".", "").lstrip("0")) <= 6 for n in numbers), numbers
    wall = json.loads(out)["groups"][0]["figures"]["wall_time"]
    assert wall["median"] == float(f"{0.1 + 0.2 + 2 / 3:.6g}")


@pytest.mark.parametrize("damage, words", [
    (lambda lines: [lines[0], lines[1].replace(",100,", ",25x2,", 1), *lines[2:]], "line 2: column episodes must be an integer, got '25x2'"),
    (lambda lines: [lines[0], lines[1].replace(",qlearning,", ',qlearn"ing,', 1), *lines[2:]], "line 2 is not written as a sweep writes it"),
    (lambda lines: [line + "\r" for line in lines[:-1]] + [lines[-1]], "line 1 ends with CR LF"),
])
def test_an_edited_results_file_is_one_line_exit_2(tmp_path, damage, words):
    runs = expand({"sweep": {"seeds": "0-2"}}).runs
    path = tmp_path / "results.csv"
    run_sweep(runs, ResultsFile(path), SerialExecutor(sweep_fakes.fake_task), Flag())
    path.write_text("\n".join(damage(path.read_text().split("\n"))))
    rc, out, err = cli("sweep", "--report", str(path))
    assert rc == 2 and out == "" and err.count("\n") == 1 and words in err and str(path) in err, err
