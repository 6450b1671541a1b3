"""A uniform scene's training episode plays a layout drawn for it alone (index -1):
its replay records where (``layout_at``), loads, draws it off the lattice, prints
it, and verifies by resetting into that layout (``reset(options={"object", "bin"})``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import load_learn
from uarm_tui.learn.episode import reset_seed
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.replay.format import load_replay, make_header, save_replay
from uarm_tui.replay.frames import replay_layout, snapshots
from uarm_tui.replay.recorder import ReplayRecorder
from uarm_tui.replay.verify import verify_replay
from uarm_tui.sim.factory import PickPlaceEnv, load_scene, scene_from_mapping

from cli_helpers import cli

ROOT = Path(__file__).resolve().parents[1]
# scenes/anywhere.toml with short episodes (the replay's length does not matter here)
ANYWHERE = dataclasses.replace(load_scene(ROOT / "scenes" / "anywhere.toml"), max_actions=40)
# its [learn] too (novelty = "egocentric": a uniform scene's states never repeat), never stopping
LEARN = dataclasses.replace(load_learn(ROOT / "scenes" / "anywhere.toml"), min_episodes=10**6, max_episodes=10**6)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> tuple[Path, dict]:
    """Training episode 1 of linear-q, seed 0, saved as the trainer's recorder saves it."""
    run = TrainingRun(PickPlaceEnv(ANYWHERE), RunState(LEARN, 0, "linear-q"))
    r = run.train_episode(record=True)
    assert r.layout == -1  # a drawn layout, not one of the check sample
    recorder = ReplayRecorder(tmp_path_factory.mktemp("replays"), scene=ANYWHERE, learn=LEARN, seed=0, agent="linear-q")
    path = recorder.save(r, "first-success", episode=1)
    return path, json.loads(path.read_text().splitlines()[0])


def drawn_start() -> dict:
    """Episode 1's layout, drawn again by a fresh environment from the episode's reset seed."""
    _, info = PickPlaceEnv(ANYWHERE).reset(seed=reset_seed(0, 1))
    return info["layout"]


def rewrite_header(path: Path, change, to: Path) -> Path:
    lines = path.read_text().splitlines()
    header = json.loads(lines[0])
    change(header)
    to.write_text("\n".join([json.dumps(header)] + lines[1:]) + "\n")
    return to


def test_a_drawn_episode_is_saved_with_where_its_layout_put_the_object_and_the_bin(recorded):
    path, header = recorded
    start = drawn_start()
    assert header["layout"] == -1
    assert header["layout_at"] == {"object": list(start["object"]), "bin": list(start["bin"])}
    assert replay_layout(load_replay(path)) == {"index": -1, "object": start["object"], "bin": start["bin"]}


def test_a_drawn_episode_verifies_by_resetting_into_its_layout(recorded):
    path, _ = recorded
    result = verify_replay(load_replay(path))
    assert result.ok, result.summary()
    assert result.steps_checked == len(load_replay(path).steps) > 0


def test_replay_verify_on_the_command_line_says_ok(recorded):
    rc, out, err = cli("replay", "--verify", str(recorded[0]))
    assert rc == 0, err
    assert ": OK: all " in out


def test_verify_plays_layout_at_so_another_object_place_is_a_difference(recorded, tmp_path):
    """Moved 4 mm (still a valid layout): verify resets there, so the steps no longer match."""
    path, header = recorded
    ox, oy = header["layout_at"]["object"]
    moved = rewrite_header(path, lambda h: h["layout_at"].update(object=[ox, round(oy + 0.004, 6)]), tmp_path / "moved.jsonl")
    result = verify_replay(load_replay(moved))
    assert not result.ok
    assert result.difference.field == "object"


def test_the_start_is_drawn_at_the_continuous_position_not_the_nearest_lattice_point(recorded):
    path, header = recorded
    start = snapshots(load_replay(path))[0]
    ox, oy = header["layout_at"]["object"]
    assert start.object == (ox, oy, 0.0)
    step = ANYWHERE.step
    (x0, _), (y0, _), _ = ANYWHERE.ranges()
    assert abs((ox - x0) / step - round((ox - x0) / step)) > 1e-3 or abs((oy - y0) / step - round((oy - y0) / step)) > 1e-3  # off the lattice
    assert start.bin[:2] == tuple(header["layout_at"]["bin"])


def test_print_names_the_drawn_layout_not_the_scene_files_positions(recorded):
    path, header = recorded
    rc, text, err = cli("replay", "--print", str(path), "--width", "200")
    assert rc == 0, err
    (ox, oy), (bx, by) = header["layout_at"]["object"], header["layout_at"]["bin"]
    assert f"drawn for this episode: object ({ox:.3f}, {oy:.3f}) · bin ({bx:.3f}, {by:.3f})" in text


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda h: h.pop("layout_at"), "layout -1 .* needs layout_at"),
        (lambda h: h.update(layout=-2), "layout must be in \\[-1, 59\\]"),
        (lambda h: h.update(layout=60), "layout must be in \\[-1, 59\\]"),  # the check sample has 60
        (lambda h: h["layout_at"].update(bin=list(h["layout_at"]["object"])), "layout_at cannot be a start layout: the bin "),
    ],
)
def test_a_bad_drawn_layout_is_refused_in_one_line(recorded, tmp_path, change, message):
    bad = rewrite_header(recorded[0], change, tmp_path / "bad.jsonl")
    with pytest.raises(UarmError, match=message) as err:
        load_replay(bad)
    assert "\n" not in str(err.value) and "line 1" in str(err.value)


def test_a_lattice_scene_still_refuses_layout_minus_one(tmp_path):
    scene = scene_from_mapping({"layout": {"object": "random"}, "max_actions": 40})
    run = TrainingRun(PickPlaceEnv(scene), RunState(LEARN, 0))
    r = run.test_episode(record=True, layout=0)
    header = make_header(r, scene=scene, learn=LEARN, seed=0, agent="qlearning", tag="test", episode=0)
    path = save_replay(tmp_path / "r.jsonl", header, list(r.steps))
    bad = rewrite_header(path, lambda h: h.update(layout=-1), tmp_path / "bad.jsonl")
    with pytest.raises(UarmError, match="layout must be in \\[0, "):
        load_replay(bad)
