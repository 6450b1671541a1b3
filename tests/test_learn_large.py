"""Large spaces, the learning side: exploring starts, training with relative moves
and the egocentric view, ``test --layouts held-out`` and ``solve``'s travel."""

from __future__ import annotations

import dataclasses
import json
import math
import random
import re

import pytest
from cli_helpers import run_cli

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import exploring_positions, exploring_start
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import load_scene, scene_from_mapping
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState

RELATIVE = dataclasses.replace(SceneConfig(), actions="relative")
SMALL_TRANSFER = """
[scene]
actions = "relative"
observation = "egocentric"

[scene.layout]
object = "random"
held_out = 0.25

[learn]
exploring_starts = 1.0
epsilon_decay = 1e-5
min_episodes = 0
max_episodes = 20000
"""


def test_exploring_starts_are_drawn_from_their_own_seeded_generator():
    starts = [(i, 0, 7) for i in range(10)]
    draws = [exploring_start(3, k, 1.0, starts) for k in range(1, 400)]
    assert draws == [exploring_start(3, k, 1.0, starts) for k in range(1, 400)]
    assert set(draws) == set(starts)  # uniform over the candidates: every one comes up
    assert draws != [exploring_start(4, k, 1.0, starts) for k in range(1, 400)]
    assert all(exploring_start(3, k, 0.0, starts) is None for k in range(1, 50))
    half = [exploring_start(3, k, 0.5, starts) for k in range(1, 2001)]
    assert 800 < sum(d is None for d in half) < 1200


def test_an_exploring_start_leaves_the_episode_generator_alone():
    """The episode's own generator (epsilon-greedy choices) is seeded apart, so
    turning exploring starts on changes where the gripper starts, nothing else drawn."""
    from uarm_tui.learn.episode import episode_seed

    before = random.Random(episode_seed(0, 5)).random()
    exploring_start(0, 5, 1.0, [(1, 1, 7)])
    assert random.Random(episode_seed(0, 5)).random() == before


def test_reset_can_start_the_gripper_at_a_start_position_and_refuses_others():
    env = PickPlaceEnv(RELATIVE)
    positions = env.start_positions
    nx, ny, nz = env.lattice.shape
    assert len(positions) == nx * ny and {p[2] for p in positions} == {nz - 1}
    for where in positions[:5]:
        obs, info = env.reset(options={"gripper": where})
        assert info["gripper"] == env.lattice.point(*where)
        assert env.decode(obs).gripper == env.lattice.cell(*where)
        assert not env.decode(obs).engaged
    with pytest.raises(ValueError, match="start positions"):
        env.reset(options={"gripper": (1, 1, 1)})  # beside the object, below its top
    lattice_env = PickPlaceEnv()  # lattice moves never reach the faces: interior xy only
    assert all(0 < ix < nx - 1 and 0 < iy < ny - 1 for ix, iy, _ in lattice_env.start_positions)


def test_exploring_heights_draws_from_every_offered_height_else_the_start_height_alone():
    """A continuous scene's env offers every height above the object; by default the
    learner draws from the start height's positions only (the order the env gives,
    so a run is what it was before the env offered more), with
    ``[learn] exploring_heights = true`` from all of them; on a lattice scene,
    which offers the start height alone, the setting changes nothing."""
    from pathlib import Path

    anywhere = PickPlaceEnv(load_scene(Path(__file__).parents[1] / "scenes" / "anywhere.toml"))
    top = int(round(anywhere.scene.start[2] / anywhere.scene.step))
    offered = anywhere.start_positions
    assert len({p[2] for p in offered}) > 1
    assert list(exploring_positions(anywhere, LearnConfig())) == [p for p in offered if p[2] == top]
    assert list(exploring_positions(anywhere, LearnConfig(exploring_heights=True))) == list(offered)
    lattice = PickPlaceEnv(RELATIVE)
    assert list(exploring_positions(lattice, LearnConfig())) == list(exploring_positions(lattice, LearnConfig(exploring_heights=True))) == list(lattice.start_positions)
    assert LearnConfig(exploring_heights=True).to_dict()["exploring_heights"] is True
    assert "exploring_heights" not in LearnConfig().to_dict()  # manifests made before it stay what they were


def test_training_with_exploring_starts_is_reproducible_and_tests_from_the_scene_start():
    learn = LearnConfig(exploring_starts=1.0, max_episodes=150, min_episodes=0)
    tables = []
    for _ in range(2):
        trainer = TrainingRun(PickPlaceEnv(RELATIVE), RunState(learn, 1))
        list(trainer.episodes())
        tables.append(trainer.values)
    assert tables[0] == tables[1]
    other = TrainingRun(PickPlaceEnv(RELATIVE), RunState(dataclasses.replace(learn, exploring_starts=0.0), 1))
    list(other.episodes())
    assert other.values != tables[0]
    test = trainer.test_episode(record=True)
    assert test.steps[0].obs == trainer.env.observe(trainer.env.start_obs)


def test_relative_moves_learn_the_report_scene_to_the_stopping_rule(default_optimum):
    """The report's scene with 8 relative actions: Q-learning with the report's
    settings reaches the report's stopping rule, and its greedy episode is the
    solver's optimum for these actions."""
    env = PickPlaceEnv(RELATIVE)
    trainer = TrainingRun(env, RunState(LearnConfig(), 0))
    list(trainer.episodes())
    assert trainer.stopped_by_rule
    test = trainer.test_episode()
    assert test.success and test.actions == trainer.optimum.least_actions
    assert test.reward == trainer.optimum.best_return
    assert trainer.optimum.least_actions > default_optimum.least_actions  # one step per action


def test_the_stopping_rule_ignores_held_out_layouts_and_test_layouts_reports_them(capsys, work):
    (work / "small.toml").write_text(SMALL_TRANSFER)
    rc, out, err = run_cli(capsys, "train", "--config", "small.toml", "--out-dir", "out", "--name", "t")
    assert rc == 0, err
    env = PickPlaceEnv(load_scene(work / "small.toml"))
    flat = " ".join(out.replace("│", " ").split())
    assert "stopping rule (the greedy policy optimal on every training layout" in flat
    optimal_all = re.search(rf"optimal on (\d+) of {len(env.layouts)} layouts", flat)
    assert optimal_all is not None
    assert len(env.held_out_layouts) == 1 and len(env.training_layouts) == len(env.layouts) - 1
    results = {}
    for which in ("training", "held-out", "all"):
        rc, out, err = run_cli(capsys, "test", "--config", "small.toml", "--table", "out/t.npz", "--layouts", which, "--json")
        assert rc == 0, err
        results[which] = json.loads(out)
        assert results[which]["set"] == which
    assert [r["index"] for r in results["held-out"]["layouts"]] == list(env.held_out_layouts)
    assert [r["index"] for r in results["training"]["layouts"]] == list(env.training_layouts)
    assert results["training"]["optimal_rate"] == 1.0  # what the stopping rule checked
    assert len(results["all"]["layouts"]) == len(env.layouts)
    assert int(optimal_all.group(1)) == sum(r["optimal"] for r in results["all"]["layouts"])
    rc, out, err = run_cli(capsys, "test", "--config", "small.toml", "--table", "out/t.npz", "--layouts", "held-out")
    assert rc == 0 and "(held-out)" in out


def test_held_out_without_a_split_is_refused_in_one_line(capsys, work):
    (work / "random.toml").write_text('[scene.layout]\nobject = "random"\n[learn]\nmax_episodes = 5\nmin_episodes = 0\n')
    rc, _, err = run_cli(capsys, "train", "--config", "random.toml", "--quiet", "--out-dir", "out", "--name", "r")
    assert rc == 0, err
    rc, out, err = run_cli(capsys, "test", "--config", "random.toml", "--table", "out/r.npz", "--layouts", "held-out")
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "no held-out split" in err and "r.npz" in err


@pytest.mark.parametrize(
    "table, message",
    [
        ({"bin_sight": 3}, 'needs scene.observation = "egocentric"'),
        ({"observation": "egocentric", "bin_sight": 1}, "at least 3"),
        ({"layout": {"held_out": 0.2}}, "needs random layouts"),
        ({"actions": "sideways"}, "scene.actions"),
        ({"observation": "allocentric"}, "scene.observation"),
    ],
)
def test_bad_large_space_settings_are_refused_with_their_key(table, message):
    with pytest.raises(Exception, match=message):
        scene_from_mapping(table)


def test_defaults_leave_the_digest_of_every_earlier_scene_alone():
    base = SceneConfig()
    spelled = scene_from_mapping({"actions": "lattice", "observation": "absolute", "bin_sight": 0})
    assert spelled.digest() == base.digest() and "actions" not in base.to_dict()
    assert RELATIVE.digest() != base.digest()
    assert "exploring_starts" not in LearnConfig().to_dict()
    assert LearnConfig(exploring_starts=0.5).to_dict()["exploring_starts"] == 0.5


def test_solve_prints_the_optimum_in_lattice_steps_and_metres(capsys, work):
    (work / "rel.toml").write_text('[scene]\nactions = "relative"\n')
    rc, out, err = run_cli(capsys, "solve", "--config", "rel.toml", "--json")
    assert rc == 0, err
    got = json.loads(out)
    moves = [s for s in got["actions"] if s["label"].startswith("move")]
    assert got["travel_steps"] == len(moves)  # a relative move is one lattice step (none blocked on the optimum)
    assert got["travel_m"] == pytest.approx(len(moves) * RELATIVE.step)
    rc, out, _ = run_cli(capsys, "solve", "--json")
    lattice = json.loads(out)
    points = [SceneConfig().start] + [
        tuple(float(v) for v in s["label"][len("move ("):-1].split(", "))
        for s in lattice["actions"] if s["label"].startswith("move")
    ]
    hops = list(zip(points, points[1:]))
    assert lattice["travel_steps"] == sum(round(sum(abs(a - b) for a, b in zip(p, q)) / 0.02) for p, q in hops)
    assert lattice["travel_m"] == pytest.approx(sum(math.dist(p, q) for p, q in hops), abs=1e-6)


def test_replays_of_exploring_starts_record_the_start_and_verify(capsys, work):
    """An episode that started the gripper elsewhere records where, and a fresh
    simulator re-creates it (in an egocentric random scene)."""
    from uarm_tui.replay.format import load_replay
    from uarm_tui.replay.verify import verify_replay

    (work / "small.toml").write_text(SMALL_TRANSFER.replace("max_episodes = 20000", "max_episodes = 300"))
    rc, _, err = run_cli(
        capsys, "train", "--config", "small.toml", "--quiet", "--out-dir", "out", "--name", "t",
        "--replays-dir", "replays", "--record-every", "50",
    )
    assert rc == 0, err
    replays = [load_replay(p) for p in sorted((work / "replays").glob("*every.jsonl"))]
    started = [r for r in replays if "start" in r.header]
    assert started, "every recorded training episode started at the scene's start"
    for r in replays:
        assert verify_replay(r).ok
    from uarm_tui.replay.frames import snapshots
    from uarm_tui.sim.lattice import Lattice

    r = started[0]
    first = snapshots(r)[0].gripper
    assert first == Lattice(r.scene).point(*r.header["start"])  # drawn where it started
    moved = [rec for rec in r.steps[:1] if rec.path]
    assert all(tuple(rec.path[0]) == first for rec in moved)  # the first move leaves from there
