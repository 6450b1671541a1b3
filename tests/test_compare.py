"""``uarm-tui compare``: the learner race writes its CSV and figures; its JSON holds the table."""

from __future__ import annotations

import json
import re
import statistics
import sys
import xml.etree.ElementTree as ET

import pytest

import sweep_fakes
from cli_helpers import cli
from uarm_tui.sweep.results import load_rows

FIGURE_KEYS = {"first optimal": "first_optimal", "stop rule": "rule_episodes", "wall s": "wall_time"}
SHORT = "[learn]\nmax_episodes = 30\nmin_episodes = 10\n"


@pytest.fixture
def config(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


def numbers(text):
    return [float(x.replace(",", "")) for x in re.findall(r"(?<![\w.])-?\d[\d,]*(?:\.\d+)?(?![\w.])", text)]


def test_compare_two_agents_three_seeds_writes_csv_and_figures(tmp_path, config, monkeypatch):
    out = tmp_path / "race"
    rc, stdout, err = cli("compare", "--agents", "qlearning,random", "--seeds", "0-2", "--config", str(config),
                          "--out", str(out), "--workers", "2", "--json")
    assert rc == 0, err
    data = json.loads(stdout)
    rows = load_rows(out / "compare.csv")
    assert sorted((r["agent"], r["seed"]) for r in rows) == [(a, s) for a in ("qlearning", "random") for s in range(3)]
    assert {r["max_episodes"] for r in rows} == {30} and all(r["status"] == "ok" for r in rows)
    assert (out / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    root = ET.parse(out / "compare.svg").getroot()
    assert root.tag.endswith("svg")
    svg_text = (out / "compare.svg").read_text()
    assert "qlearning: success per episode" in svg_text and "random: actions per episode" in svg_text
    assert data["figures"] == [str(out / "compare.png"), str(out / "compare.svg")]
    # the JSON's table, checked against the CSV
    table = {g["group"]["agent"]: g for g in data["table"]}
    for agent in ("qlearning", "random"):
        mine = [r for r in rows if r["agent"] == agent]
        assert table[agent]["runs"] == 3
        assert table[agent]["figures"]["wall_time"]["median"] == pytest.approx(statistics.median(r["wall_time"] for r in mine), rel=1e-5)
        reached = [r["first_optimal"] for r in mine if r["first_optimal"] is not None]
        assert table[agent]["reached_optimum"] == len(reached)
    # a rerun of the same race resumes it: nothing to run, the figures drawn again
    args = ("compare", "--agents", "qlearning,random", "--seeds", "0-2", "--config", str(config), "--out", str(out))
    csv_before = (out / "compare.csv").read_bytes()
    rc, stdout, err = cli(*args, "--json")
    assert rc == 0, err
    again = json.loads(stdout)
    assert (again["runs"], again["already_done"]) == (0, 6) and again["table"] == data["table"]
    assert (out / "compare.csv").read_bytes() == csv_before and again["figures"] == data["figures"]
    # the file of another race is refused, and left as it is
    rc, _, err = cli("compare", "--agents", "qlearning", "--seeds", "0-2", "--config", str(config), "--out", str(out))
    assert rc == 2 and "compare.csv: holds the runs of another race" in err and "--force" in err and err.count("\n") == 1
    assert (out / "compare.csv").read_bytes() == csv_before
    # without matplotlib: the table and one line saying how to get the figures (none left from before)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    rc, human, err = cli(*args, "--workers", "1", "--force")
    assert rc == 0, err
    assert "figures: pip install 'uarm-tui[plot]'" in human
    assert (out / "compare.csv").exists() and not (out / "compare.png").exists() and not (out / "compare.svg").exists()
    # every number of the human table is in the JSON (as shown, rounded). The second race has the same
    # figures but its own wall times: those are checked against its own CSV instead.
    walls = {a: sorted(r["wall_time"] for r in load_rows(out / "compare.csv") if r["agent"] == a) for a in table}
    json_numbers = numbers(json.dumps(data["table"]))
    body = human.split("┡", 1)[1].split("└", 1)[0]
    agent = None
    checked = 0
    for line in body.splitlines():
        cells = [c.strip() for c in line.strip("│").split("│")]
        if len(cells) < 7 or set(line) <= set("├┼─┤"):
            continue
        agent = cells[0] or agent
        if cells[0]:
            assert cells[1] == "3" and cells[2] == f"{table[agent]['reached_optimum']}/3"
            assert cells[3] == f"{table[agent]['stopped_by_rule']}/3"
        values = numbers(cells[6])
        est = table[agent]["figures"][FIGURE_KEYS[cells[4]]]
        if est is not None:
            assert cells[5] == f"{est['reached']}/{est['n']}"
            assert cells[6].startswith("never") == (est["median"] == "never")
        if cells[4] == "wall s":
            median, lo, hi = values
            assert median == pytest.approx(statistics.median(walls[agent]), abs=0.006)
            assert walls[agent][0] - 0.006 <= lo <= median <= hi <= walls[agent][-1] + 0.006
        elif cells[5] == "0":
            assert table[agent]["figures"][FIGURE_KEYS[cells[4]]] is None  # "-" in the table: null in the JSON
        else:
            for x in values:
                assert any(abs(x - y) <= 0.051 for y in json_numbers), (x, line)
        checked += 1
    assert checked == 6  # two agents, three figures each


def test_compare_refuses_bad_agents_and_seeds(tmp_path):
    for flags, words in [(("--agents", "qlearning,nope"), "--agents: unknown agent 'nope'"),
                         (("--seeds", "5-1"), "--seeds: range 5-1 runs backwards")]:
        rc, out, err = cli("compare", *flags, "--out", str(tmp_path / "o"))
        assert rc == 2 and out == "" and words in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_a_race_interrupted_by_ctrl_c_resumes_and_then_draws_its_figures(tmp_path, config, monkeypatch):
    out = tmp_path / "race"
    args = ("compare", "--agents", "qlearning,random", "--seeds", "0-2", "--config", str(config), "--out", str(out),
            "--workers", "1")

    presser = sweep_fakes.ctrl_c_after_first_row(out / "compare.csv")
    rc, stdout, err = cli(*args)
    presser.join()
    assert rc == 130, err
    assert "rerun the same command" in stdout and not (out / "compare.png").exists()
    kept = len(load_rows(out / "compare.csv"))
    assert 1 <= kept < 6
    rc, stdout, err = cli(*args, "--json")
    assert rc == 0, err
    data = json.loads(stdout)
    assert (data["already_done"], data["runs"]) == (kept, 6 - kept) and f"resuming the race in {out}" in err
    assert len(load_rows(out / "compare.csv")) == 6 and [t["runs"] for t in data["table"]] == [3, 3]
    assert data["figures"] == [str(out / "compare.png"), str(out / "compare.svg")]
    # a row whose curves are missing is redone (its curves are needed for the figure). What is checked
    # from here on is the rows and curves, which compare keeps whether or not it can draw: without
    # matplotlib it draws nothing (2 s a figure)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    (one,) = list((out / "curves").glob("*.npz"))[:1]
    one.unlink()
    rc, stdout, err = cli(*args, "--json")
    assert rc == 0 and json.loads(stdout)["runs"] == 1 and one.exists()
    # --force still discards the race
    rc, stdout, err = cli(*args, "--json", "--force")
    assert rc == 0 and (json.loads(stdout)["already_done"], json.loads(stdout)["runs"]) == (0, 6)


def test_stopped_runs_carry_their_last_value_and_rates_stay_within_0_and_1():
    from uarm_tui.sweep.figures import smoothed_band

    solved = [0.0, 1.0, 1.0, 1.0]  # stopped after 4 episodes, solved
    going = [0.0] * 8
    mean, lo, hi = smoothed_band([solved, going], window=1, length=8, bounds=(0.0, 1.0))
    assert list(mean) == [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]  # not a "fall" to 0 when the solved run stopped
    mean, lo, hi = smoothed_band([[1.0] * 5, [1.0] * 5, [0.0] * 5], window=1, length=5, bounds=(0.0, 1.0))
    assert (lo >= 0).all() and (hi <= 1).all() and hi[0] == 1.0  # unclipped, the band reaches 1.31


def _fake_curves(rng, n):
    success = [rng.random() < k / n for k in range(n)]
    return {"first": 1, "success": success, "reward": [12.0 if s else -3.0 for s in success],
            "actions": [5 if s else 100 for s in success], "explorations": [rng.randrange(3) for _ in range(n)]}


def test_the_figure_has_one_episode_range_a_headline_panel_and_a_small_svg(tmp_path):
    import random

    from uarm_tui.sweep.figures import draw_compare, save_figure

    rng = random.Random(0)
    agents = ["qlearning", "double-q"]
    curves = {"qlearning": [_fake_curves(rng, rng.randrange(500, 2000)) for _ in range(30)],
              "double-q": [_fake_curves(rng, rng.randrange(500, 3000)) for _ in range(30)]}
    table = {"qlearning": {"figures": {"first_optimal": {"n": 30, "reached": 30, "median": 1500.0, "ci_low": 1200.0, "ci_high": 1700.0}}},
             "double-q": {"figures": {"first_optimal": {"n": 30, "reached": 10, "median": "never", "ci_low": 2500.0, "ci_high": "never"}}}}
    fig = draw_compare(agents, curves, {a: list(range(30)) for a in agents}, table)
    longest = max(len(c["success"]) for runs in curves.values() for c in runs)
    episode_axes = [ax for ax in fig.axes if ax.get_xlabel() == "episode" and "first optimal" not in ax.get_title()]
    assert len(episode_axes) == 2 + 3 * len(agents)
    assert {ax.get_xlim() for ax in episode_axes} == {(0.5, longest + 0.5)}  # one x range
    (head,) = [ax for ax in fig.axes if "episodes to the first optimal policy" in ax.get_title()]
    texts = [t.get_text() for t in head.texts]
    assert "1,500  (30/30 reached)" in texts and "never  (10/30 reached)" in texts
    rate = [ax for ax in fig.axes if ax.get_ylabel() == "success rate"][0]
    assert rate.get_ylim() == (0.0, 1.0)
    png, svg = save_figure(fig, tmp_path / "compare")
    assert svg.stat().st_size < 1_000_000  # 60 seeds of up to 3,000 episodes; 9.7 MB as vector paths
