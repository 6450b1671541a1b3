"""One number style for people (uarm_tui/numbers.py), in train, test, solve and JSON (issue 20)."""

from __future__ import annotations

import json
import math
import re

import pytest
from cli_helpers import run_cli

from uarm_tui import numbers


@pytest.mark.parametrize(
    "got, want",
    [
        (numbers.degrees(-0.3), "0°"),
        (numbers.degrees(-12.4), "-12°"),
        (numbers.degrees(3), "+3°"),
        (numbers.per_second(1, "episode"), "1 episode/s"),
        (numbers.per_second(2.456, "episode"), "2.46 episodes/s"),
        (numbers.per_second(12_345.4, "step"), "12,345 steps/s"),
        (numbers.signed(0), "0"),
        (numbers.signed(-0.0), "0"),
        (numbers.signed(12), "+12"),
        (numbers.percent(0.153), "15.3%"),
        (numbers.duration(4.12), "4.1 s"),
        (numbers.duration(65), "1 min 05 s"),
        (numbers.duration(7_300), "2 h 01 min"),
        (numbers.plural(384, "success"), "384 successes"),
        (numbers.plural(1, "action"), "1 action"),
    ],
)
def test_numbers_for_people(got, want):
    assert got == want


def test_json_floats_are_rounded_for_people():
    assert numbers.for_json({"median": 1.5410499999999998, "xs": [0.1 + 0.2, -0.0, 3], "ok": True}) == {
        "median": 1.54105, "xs": [0.3, 0, 3], "ok": True,
    }


def _floats(obj):
    if isinstance(obj, float):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _floats(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _floats(v)


@pytest.mark.parametrize("argv", [["train", "--episodes", "30", "--no-replays", "--json"], ["solve", "--json"], ["test", "--json"]])
def test_json_output_has_no_float_noise(capsys, work, argv):
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 0, err
    for f in _floats(json.loads(out)):
        assert len(re.sub(r"[^0-9]", "", f"{f:.15g}").lstrip("0")) <= numbers.SIGNIFICANT, f


def test_quiet_train_says_why_it_stopped_in_words(capsys, work):
    rc, out, err = run_cli(capsys, "train", "--max-episodes", "3", "--min-episodes", "0", "--no-replays", "--quiet")
    assert rc == 0, err
    assert "(stopped at the episode cap)" in out and "_" not in out.split(";")[0].split(":", 1)[1]


def test_a_finished_run_that_never_succeeded_says_never(capsys, work):
    rc, out, err = run_cli(capsys, "train", "--max-episodes", "3", "--min-episodes", "0", "--no-replays")
    assert rc == 0, err
    assert re.search(r"first success\s+│ never", out) and re.search(r"first optimal policy\s+│ never", out)
    assert "none yet" not in out


def test_a_run_cut_short_by_its_budget_says_not_yet(capsys, work):
    rc, out, err = run_cli(capsys, "train", "--episodes", "3", "--no-replays")
    assert rc == 0, err
    assert re.search(r"first optimal policy\s+│ not yet", out)


def test_solve_names_path_length_and_axis_length_consistently(capsys, work):
    """The path's length (straight moves) checked against the action labels, independently
    of the solver's own replay; the axis count times the step is the metres printed."""
    rc, out, err = run_cli(capsys, "solve")
    assert rc == 0, err
    m = re.search(r"gripper path: ([\d.]+) m, each move in a straight line; along the axes (\d+) lattice steps "
                  r"of ([\d.]+) m \(([\d.]+) m\)", out)
    assert m, out
    path_m, steps, step, axes_m = float(m[1]), int(m[2]), float(m[3]), float(m[4])
    assert math.isclose(steps * step, axes_m)
    at, length, axis = (-0.30, -0.10, 0.14), 0.0, 0
    for x, y, z in re.findall(r"move \((-?[\d.]+), (-?[\d.]+), (-?[\d.]+)\)", out):
        to = (float(x), float(y), float(z))
        length += math.dist(at, to)
        axis += round(sum(abs(a - b) for a, b in zip(at, to)) / step)
        at = to
    assert math.isclose(length, path_m, abs_tol=5e-4) and axis == steps
    assert len([ln for ln in out.splitlines() if ln.strip()]) == 9
