"""A sweep plan is counted before it is expanded: too many scenes, [learn]
combinations or runs are refused in one line naming the count and the bound,
before any scene or setting is checked or any run is built (before: 10,000
[scenes.*] variants took 28 s, and 1,000,000 seeds 32 s and 385 MB, to plan)."""

from __future__ import annotations

import pytest

import uarm_tui.learn.config as learn_config
import uarm_tui.sim.factory as factory
from cli_helpers import cli
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sweep import plan
from uarm_tui.sweep.plan import MAX_RUNS, MAX_SCENES, MAX_SETTINGS, check_runs, expand, preset


@pytest.fixture
def nothing_built(monkeypatch):
    """Checking a scene or a setting, or making a run's key, fails the test."""
    def refuse(*a, **k):
        raise AssertionError("built before the plan was counted")

    monkeypatch.setattr(factory, "scene_from_mapping", refuse)
    monkeypatch.setattr(factory, "load_scene", refuse)
    monkeypatch.setattr(learn_config, "learn_from_mapping", refuse)
    monkeypatch.setattr(plan, "run_key", refuse)


def variants(n: int) -> dict:
    return {f"v{i}": {"max_actions": i + 1} for i in range(n)}


def test_too_many_scene_variants_are_refused_before_any_is_checked(nothing_built):
    n = MAX_SCENES * 10
    with pytest.raises(UarmError, match=rf"make {n:,} scenes; at most {MAX_SCENES:,} are supported") as err:
        expand({"scenes": variants(n)}, "big.toml")
    assert str(err.value).startswith("big.toml: ")
    with pytest.raises(UarmError, match=rf"make {MAX_SCENES + 1:,} scenes"):  # files count too
        expand({"sweep": {"scenes": ["a.toml"]}, "scenes": variants(MAX_SCENES)}, "big.toml")


def test_too_many_learn_combinations_are_refused_before_any_is_checked(nothing_built):
    lists = {"epsilon": [i / 100 for i in range(1, 51)], "discount": [i / 100 for i in range(1, 51)]}
    with pytest.raises(UarmError, match=rf"make 2,500 combinations of settings \(50 x 50\); at most {MAX_SETTINGS:,}"):
        expand({"learn": lists}, "big.toml")


def test_the_product_of_the_axes_is_refused_before_any_run_is_built(nothing_built):
    seeds = MAX_RUNS // 2
    data = {"sweep": {"agents": ["qlearning", "sarsa"], "seeds": f"0-{seeds - 1}"}, "scenes": variants(2)}
    with pytest.raises(UarmError, match=rf"the grid has {4 * seeds:,} runs \(2 scenes x 1 settings x 2 agents x "
                                        rf"{seeds:,} seeds\); at most {MAX_RUNS:,} are supported"):
        expand(data, "big.toml")


def test_the_bound_itself_is_allowed():
    check_runs(1, 1, 1, MAX_RUNS)
    check_runs(2, 5, 2, MAX_RUNS // 20)
    with pytest.raises(UarmError, match="the grid has"):
        check_runs(1, 1, 1, MAX_RUNS + 1)
    plan_ = expand({"scenes": variants(3), "learn": {"epsilon": [0.1, 0.2]}, "sweep": {"seeds": "0-1"}})
    assert len(plan_.runs) == 3 * 2 * 2  # a small grid is still expanded whole


def test_a_race_of_too_many_runs_is_refused_before_any_is_built(monkeypatch):
    monkeypatch.setattr(plan, "run_key", lambda *a, **k: pytest.fail("a run was built"))
    with pytest.raises(UarmError, match=rf"the grid has {2 * MAX_RUNS:,} runs"):
        preset(("qlearning", "sarsa"), tuple(range(MAX_RUNS)), SceneConfig(), LearnConfig())


def test_the_command_refuses_a_large_plan_in_one_line(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("[sweep]\nseeds = \"0-99\"\n" + "".join(f"[scenes.v{i}]\nmax_actions = {i + 1}\n" for i in range(MAX_SCENES + 1)))
    for extra in ((), ("--dry-run",)):
        rc, out, err = cli("sweep", str(path), *extra, "--out", str(tmp_path / "o"))
        assert rc == 2 and out == "" and err.count("\n") == 1
        assert str(path) in err and f"{MAX_SCENES + 1:,} scenes" in err and f"at most {MAX_SCENES:,}" in err
    assert not (tmp_path / "o").exists()
