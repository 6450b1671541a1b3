"""A random scene's replay records its start layout's positions (header ``layout_at``),
so drawing it builds no simulator; replays written before that field still load."""

from __future__ import annotations

import json

import pytest

import uarm_tui.sim.factory as factory
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.run import TrainingRun
from uarm_tui.replay.format import load_replay, make_header, save_replay
from uarm_tui.replay.frames import replay_layout, snapshots
from uarm_tui.replay.verify import verify_replay
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import PickPlaceEnv, scene_from_mapping

RANDOM = scene_from_mapping({"layout": {"object": "random"}})  # 4 layouts
LEARN = LearnConfig()


@pytest.fixture(scope="module")
def env():
    return PickPlaceEnv(RANDOM)


def saved(tmp_path, env, k: int, name: str = "r.jsonl"):
    trainer = TrainingRun(env, RunState(LEARN, 0))
    r = trainer.test_episode(record=True, layout=k)
    header = make_header(r, scene=RANDOM, learn=LEARN, seed=0, agent="qlearning", tag="test", episode=0)
    return save_replay(tmp_path / name, header, list(r.steps)), header


def rewrite_header(path, change) -> None:
    lines = path.read_text().splitlines()
    header = json.loads(lines[0])
    change(header)
    path.write_text("\n".join([json.dumps(header)] + lines[1:]) + "\n")


def test_the_header_says_where_the_layout_puts_the_object_and_the_bin(tmp_path, env):
    k = len(env.layouts) - 1  # not the scene's own object position
    path, header = saved(tmp_path, env, k)
    lay = env.layouts[k]
    assert header["layout"] == k
    assert header["layout_at"] == {"object": list(lay["object"]), "bin": list(lay["bin"])}
    assert lay["object"] != (RANDOM.object.x, RANDOM.object.y)
    assert verify_replay(load_replay(path)).ok


def test_drawing_a_replay_builds_no_simulator(tmp_path, env, monkeypatch):
    k = len(env.layouts) - 1
    path, _ = saved(tmp_path, env, k)
    replay = load_replay(path)

    def no_simulator(*args, **kwargs):
        raise AssertionError("the layouts were looked up in the simulator")

    monkeypatch.setattr("uarm_tui.replay.frames.start_layouts", no_simulator)
    assert replay_layout(replay) == env.layouts[k]
    start = snapshots(replay)[0]
    assert start.object[:2] == env.layouts[k]["object"] and start.bin[:2] == env.layouts[k]["bin"]


def test_a_replay_from_before_layout_at_still_loads_and_draws_the_same(tmp_path, env):
    k = len(env.layouts) - 1
    path, _ = saved(tmp_path, env, k)
    new = snapshots(load_replay(path))[0]
    rewrite_header(path, lambda h: h.pop("layout_at"))
    old = load_replay(path)
    assert "layout_at" not in old.header
    assert replay_layout(old) == env.layouts[k] and snapshots(old)[0] == new
    assert verify_replay(old).ok


def test_a_fixed_scene_replay_has_no_layout_fields(tmp_path):
    trainer = TrainingRun(PickPlaceEnv(), RunState(LEARN, 0))
    r = trainer.test_episode(record=True)
    header = make_header(r, scene=SceneConfig(), learn=LEARN, seed=0, agent="qlearning", tag="test", episode=0)
    assert "layout" not in header and "layout_at" not in header
    assert replay_layout(load_replay(save_replay(tmp_path / "f.jsonl", header, list(r.steps)))) is None


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda h: h["layout_at"].update(object=[5.0, 0.0]), "layout_at.object = .* is outside the active space"),
        (lambda h: h["layout_at"].update(bin=[-0.25]), "layout_at.bin"),
        (lambda h: h["layout_at"].update(table=[0.0, 0.0]), "unknown field 'layout_at.table'"),
        (lambda h: h.pop("layout"), "layout_at needs the layout"),
    ],
)
def test_a_bad_layout_at_is_refused_in_one_line(tmp_path, env, change, message):
    path, _ = saved(tmp_path, env, 0)
    rewrite_header(path, change)
    with pytest.raises(UarmError, match=message) as err:
        load_replay(path)
    assert "\n" not in str(err.value) and "line 1" in str(err.value)


def test_verify_tells_a_layout_at_that_is_not_the_layouts(tmp_path, env):
    path, _ = saved(tmp_path, env, 1)
    other = env.layouts[2]["object"]
    rewrite_header(path, lambda h: h["layout_at"].update(object=list(other)))
    result = verify_replay(load_replay(path))
    assert not result.ok and "start layout's object differs" in result.summary()


def test_the_factory_start_layouts_are_the_environments(env):
    assert factory.start_layouts(RANDOM) == env.layouts
