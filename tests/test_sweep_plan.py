"""Sweep files: axes, grid expansion, stable run keys, and bad files refused in one line."""

from __future__ import annotations

import itertools
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_helpers import cli
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.sweep.plan import MAX_RUNS, expand, load_plan, parse_seeds, run_key
from uarm_tui.sim.config import SceneConfig

AGENT_NAMES = ("qlearning", "random")

axis_values = st.lists(st.sampled_from([0.1, 0.2, 0.3, 0.5, 0.9]), min_size=1, max_size=3, unique=True)


@settings(max_examples=40, deadline=None)
@given(
    agents=st.lists(st.sampled_from(AGENT_NAMES), min_size=1, max_size=2, unique=True),
    seeds=st.lists(st.integers(0, 2**32 - 1), min_size=1, max_size=4, unique=True),
    epsilons=axis_values,
    discounts=st.one_of(axis_values, st.sampled_from([0.8, 0.95])),
)
def test_the_grid_is_every_combination_with_one_key_each(agents, seeds, epsilons, discounts):
    data = {"sweep": {"agents": agents, "seeds": seeds}, "learn": {"epsilon": epsilons, "discount": discounts}}
    plan = expand(data)
    n_disc = len(discounts) if isinstance(discounts, list) else 1
    assert len(plan.runs) == len(agents) * len(seeds) * len(epsilons) * n_disc
    assert len({r.key for r in plan.runs}) == len(plan.runs)
    expected = {
        (a, s, e, d)
        for a, s, e, d in itertools.product(agents, seeds, epsilons, discounts if isinstance(discounts, list) else [discounts])
    }
    assert {(r.agent, r.seed, r.learn["epsilon"], r.learn["discount"]) for r in plan.runs} == expected
    # a key depends on the run's own settings only, not on the rest of the grid
    for r in plan.runs[:3]:
        alone = expand({"sweep": {"agents": [r.agent], "seeds": [r.seed]},
                        "learn": {"epsilon": r.learn["epsilon"], "discount": r.learn["discount"]}})
        assert [x.key for x in alone.runs] == [r.key]


def test_a_key_changes_with_every_setting_and_not_with_spelling():
    base = dict(agent="qlearning", seed=0, scene_digest=SceneConfig().digest(), learn=LearnConfig().to_dict(), budget=None)
    key = run_key(**base)
    variants = [
        {"agent": "random"}, {"seed": 1}, {"budget": 100},
        {"scene_digest": SceneConfig(max_actions=50).digest()},
        {"learn": LearnConfig(epsilon=0.2).to_dict()}, {"learn": LearnConfig(q_init=1.0).to_dict()},
    ]
    for change in variants:
        assert run_key(**{**base, **change}) != key, change
    # the same settings written differently in a sweep file are the same run
    a = expand({"learn": {"learn_rate": 1, "max_episodes": 500}}).runs[0].key
    b = expand({"learn": {"learn_rate": 1.0, "max_episodes": 500.0}}).runs[0].key
    assert a == b
    assert expand({}).runs[0].key == key  # the defaults: one run, qlearning, seed 0


def test_seeds_as_ranges_and_lists():
    assert parse_seeds("0-29") == tuple(range(30))
    assert parse_seeds("0-2, 7, 10-11") == (0, 1, 2, 7, 10, 11)
    assert parse_seeds([5, 3]) == (5, 3)
    assert parse_seeds(4) == (4,)
    for bad, words in [("3-1", "backwards"), ("a-b", "ranges"), ("0-3,2", "twice"), ([], "empty"),
                       ([1.5], "integer"), ("0-4294967296", "4294967295"), (True, "integer")]:
        with pytest.raises(UarmError, match=words):
            parse_seeds(bad)


def test_scene_variants_and_files(tmp_path):
    (tmp_path / "low.toml").write_text("[scene]\nmax_actions = 40\n")
    (tmp_path / "sweep.toml").write_text(
        '[sweep]\nseeds = "0-1"\nscenes = ["low.toml"]\n'
        "[scene]\nmax_actions = 60\n"
        "[scenes.base]\n"
        "[scenes.tall-bin]\nbin = { height = 0.1 }\n"
    )
    plan = load_plan(tmp_path / "sweep.toml")
    assert plan.axes["scene"] == ("low", "base", "tall-bin")
    by_name = {r.scene_name: r for r in plan.runs}
    assert by_name["low"].scene["max_actions"] == 40  # a file is a whole scene: [scene] does not apply
    assert by_name["base"].scene["max_actions"] == 60
    assert by_name["tall-bin"].scene["max_actions"] == 60 and by_name["tall-bin"].scene["bin"]["height"] == 0.1
    assert by_name["tall-bin"].scene["bin"]["wall"] == SceneConfig().bin.wall  # merged, not replaced
    assert len(plan.runs) == 6 and len({r.scene_digest for r in plan.runs}) == 3


@pytest.mark.parametrize(
    "text, words",
    [
        ('[sweep]\nagents = ["qlearning", "nope"]\n', "sweep.agents: unknown agent 'nope'"),
        ("[learn]\nepsilno = [0.1]\n", "unknown key learn.epsilno"),
        ("[learn]\nepsilon = [0.1, 2.0]\n", "learn.epsilon must be in [0, 1], got 2.0"),
        ("[learn]\nepsilon = []\n", "learn.epsilon is an empty list"),
        ("[learn]\nepsilon = [0.3, 0.3]\n", "learn.epsilon lists 0.3 twice"),
        ("[sweeep]\n", "unknown table [sweeep]"),
        ("[sweep]\nseed = 3\n", "unknown key sweep.seed"),
        ('[sweep]\nseeds = "9-2"\n', "backwards"),
        ("[sweep]\nepisodes = 0\n", "sweep.episodes must be in"),
        ("[scenes.a]\nbin = { x = 5.0 }\n", "[scenes.a]: scene.bin"),
        ("[scenes.a]\n[scenes.b]\n", "scenes a and b are the same scene"),
        ('[sweep]\nscenes = ["missing.toml"]\n', "no such file"),
        ("[sweep\n", "invalid TOML"),
    ],
)
def test_a_bad_sweep_file_is_one_line_exit_2(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(UarmError) as caught:
        load_plan(path)
    assert words in str(caught.value) and str(tmp_path) in str(caught.value)  # names the file
    rc, out, err = cli("sweep", str(path), "--dry-run")
    assert rc == 2 and out == ""
    assert err.startswith("uarm-tui: error: ") and err.count("\n") == 1, err


def test_dry_run_prints_the_plan_and_an_estimate(tmp_path):
    path = tmp_path / "plan.toml"
    path.write_text('[sweep]\nagents = ["qlearning", "random"]\nseeds = "0-9"\nepisodes = 20\n[learn]\nepsilon = [0.2, 0.4]\n')
    rc, out, err = cli("sweep", str(path), "--dry-run", "--workers", "2", "--out", str(tmp_path / "o"))
    assert rc == 0, err
    assert "40 runs, 40 to run" in out and "seed" in out and "0-9" in out and "0.2, 0.4" in out
    assert "calibration: 20 episodes" in out and "estimate: 20 episodes per run" in out
    assert not (tmp_path / "o").exists()  # a dry run writes nothing


def test_the_command_needs_a_sweep_file_or_a_report(tmp_path):
    rc, out, err = cli("sweep")
    assert rc == 2 and "give a sweep file" in err and err.count("\n") == 1
    (tmp_path / "s.toml").write_text("")
    rc, out, err = cli("sweep", str(tmp_path / "s.toml"), "--report", str(tmp_path / "r.csv"))
    assert rc == 2 and "not both" in err
    rc, out, err = cli("sweep", str(tmp_path / "s.toml"), "--workers", "0")
    assert rc == 2 and "argument --workers: must be in [1, 4096], got 0" in err


@pytest.mark.parametrize("ranges", [10, 100])
def test_seed_specs_are_counted_before_they_are_expanded(tmp_path, ranges):
    spec = ",".join(f"{i * 1_000_000}-{i * 1_000_000 + 999_999}" for i in range(ranges))  # a million seeds each
    path = tmp_path / "big.toml"
    path.write_text(f'[sweep]\nseeds = "{spec}"\n')
    with pytest.raises(UarmError, match=f"sweep.seeds has {ranges * 1_000_000:,} seeds; at most {MAX_RUNS:,}"):
        load_plan(path)  # counted, not expanded (before: 36 s and 1.3 GB, or a MemoryError)
    rc, out, err = cli("sweep", str(path), "--dry-run")
    assert rc == 2 and out == "" and err.count("\n") == 1 and str(path) in err
    assert parse_seeds(f"0-{MAX_RUNS - 1}") == tuple(range(MAX_RUNS))  # the bound itself is allowed


def test_dry_run_prints_the_plan_and_the_failure_when_the_first_run_cannot_train(tmp_path):
    path = tmp_path / "plan.toml"
    path.write_text('[sweep]\nseeds = "0-1"\nepisodes = 5\n[scenes.hopeless]\nmax_actions = 1\n[scenes.base]\n')
    rc, out, err = cli("sweep", str(path), "--dry-run", "--workers", "1", "--out", str(tmp_path / "o"))
    assert rc == 0, err
    assert "4 runs, 4 to run" in out and "hopeless, base" in out  # the plan
    assert "calibration: 5 episodes" in out  # the estimate, from the first setting that can train
    (failure,) = [line for line in out.splitlines() if line.startswith("calibration failed")]
    assert "(hopeless, qlearning, seed 0)" in failure and "cannot be solved" in failure and "recorded as errors" in failure
    rc, out, err = cli("sweep", str(path), "--dry-run", "--workers", "1", "--json")
    assert rc == 0 and json.loads(out)["calibration_failures"][0]["scene"] == "hopeless"
