"""The replay file format: exact round trips, strict validation, atomic no-overwrite saves."""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import run_episode
from uarm_tui.replay.format import (
    FORMAT,
    MAX_LINE_BYTES,
    VERSION,
    ReplayExistsError,
    load_replay,
    make_header,
    save_replay,
    step_to_json,
)
from uarm_tui.replay.listing import list_replays, scan_replays
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel

SCENE = SceneConfig()
MODEL = SceneModel(SCENE)  # shared exact transition cache: examples stay fast
COUNTER = itertools.count()
N_ACTIONS = int(PickPlaceEnv(model=MODEL).action_space.n)


class ScriptedAgent:
    """Plays a given action list (cycling) and reports given Q-values, so Hypothesis
    controls every recorded field an agent contributes."""

    def __init__(self, actions: list[int], explored: list[bool], q_rows: list[list[float]]) -> None:
        self.actions, self.explored, self.q_rows = actions, explored, q_rows
        self.i = 0
        self.values = self

    def act(self, obs: int, epsilon: float, rng: random.Random) -> tuple[int, bool]:
        k = self.i
        self.i += 1
        return self.actions[k % len(self.actions)], self.explored[k % len(self.explored)]

    def behaviour_epsilon(self, epsilon: float) -> float:
        return epsilon

    def action_values(self, obs: int) -> np.ndarray:
        return np.array(self.q_rows[(self.i - 1) % len(self.q_rows)], dtype=np.float64)

    def learn(self, *args: object) -> None:
        pass


floats = st.floats(allow_nan=False, allow_infinity=False)
episodes = st.fixed_dictionaries(
    {
        "actions": st.lists(st.integers(0, N_ACTIONS - 1), min_size=1, max_size=12),
        "explored": st.lists(st.booleans(), min_size=1, max_size=5),
        "q_rows": st.lists(st.lists(floats, min_size=N_ACTIONS, max_size=N_ACTIONS), min_size=1, max_size=3),
        "episode": st.integers(1, 10**6),
        "seed": st.integers(0, 2**63 - 1),
        "epsilon": st.floats(0.0, 1.0),
        "tag": st.sampled_from(["first-success", "every"]),
        "checksum": st.one_of(st.none(), st.text("0123456789abcdef", min_size=64, max_size=64)),
    }
)


def record(ep: dict) -> tuple[dict, tuple]:
    env = PickPlaceEnv(model=MODEL)
    agent = ScriptedAgent(ep["actions"], ep["explored"], ep["q_rows"])
    result = run_episode(env, agent, ep["episode"], ep["epsilon"], random.Random(0), learn=False, record=True)  # type: ignore[arg-type]
    header = make_header(
        result, scene=SCENE, learn=LearnConfig(), seed=ep["seed"], agent="qlearning",
        tag=ep["tag"], episode=ep["episode"], table_checksum=ep["checksum"],
    )  # fmt: skip
    return header, result.steps


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ep=episodes)
def test_round_trip_is_exact(tmp_path: Path, ep: dict) -> None:
    header, steps = record(ep)
    path = tmp_path / f"r{next(COUNTER)}.jsonl"
    save_replay(path, header, steps)
    loaded = load_replay(path)
    assert loaded.steps == steps  # every field, floats bit for bit
    assert loaded.header == json.loads(json.dumps(header))
    assert loaded.scene == SCENE and loaded.learn == LearnConfig()
    for a, b in zip(loaded.steps, steps):  # -0.0 == 0.0, so compare representations too
        assert [repr(x) for x in a.q_values] == [repr(x) for x in b.q_values]


def test_every_step_field_is_written() -> None:
    header, steps = record({"actions": [0, 60], "explored": [False], "q_rows": [[0.5] * N_ACTIONS], "episode": 3,
                            "seed": 0, "epsilon": 0.1, "tag": "every", "checksum": None})  # fmt: skip
    fields = {f.name for f in dataclasses.fields(steps[0])}
    line = step_to_json(steps[0], PickPlaceEnv(model=MODEL).lattice)
    assert fields <= set(line) and "gripper_level" in line
    assert line["gripper_level"] == PickPlaceEnv(model=MODEL).lattice.index_of(steps[0].gripper[2], 2)


@pytest.fixture(scope="module")
def sample(tmp_path_factory: pytest.TempPathFactory) -> Path:
    header, steps = record({"actions": [0, 60, 45, 43, 61], "explored": [False], "q_rows": [[0.25] * N_ACTIONS],
                            "episode": 7, "seed": 1, "epsilon": 0.2, "tag": "every", "checksum": None})  # fmt: skip
    return save_replay(tmp_path_factory.mktemp("sample") / "sample.jsonl", header, steps)


def rewrite(src: Path, dst: Path, edit) -> Path:
    lines = [json.loads(x) for x in src.read_text().splitlines()]
    edit(lines)
    dst.write_text("".join(json.dumps(x) + "\n" for x in lines))
    return dst


def refused(path: Path) -> str:
    with pytest.raises(UarmError) as info:
        load_replay(path)
    msg = str(info.value)
    assert msg.startswith(str(path)) and "\n" not in msg
    return msg


def test_sample_is_a_successful_episode(sample: Path) -> None:
    r = load_replay(sample)
    assert r.outcome["success"] and r.outcome["actions"] == 5 and len(r.steps) == 5


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda ls: ls[0].update(version=VERSION + 1), "line 1: replay format version 2 is newer"),
        (lambda ls: ls[0].update(version="one"), "line 1: unknown replay format version 'one'"),
        (lambda ls: ls[0].update(format="something-else"), "line 1: not a uarm-tui replay"),
        (lambda ls: ls[0].pop("scene"), "line 1: missing field 'scene'"),
        (lambda ls: ls[0]["outcome"].pop("return"), "line 1: missing field 'outcome.return'"),
        (lambda ls: ls[2].pop("reward"), "line 3: missing field 'reward'"),
        (lambda ls: ls[2].update(reward="big"), "line 3: reward must be a number"),
        (lambda ls: ls[2].update(extra=1), "line 3: unknown field 'extra'"),
        (lambda ls: ls[2].update(action=N_ACTIONS), "line 3: action must be in"),
        (lambda ls: ls[0].update(episode=10**13), "line 1: episode must be in [0, 1000000000000], got"),
        (lambda ls: ls[2].update(label="disengage"), "line 3: label 'disengage' does not match action 60"),
        (lambda ls: ls[2].update(index=5), "line 3: step index 5 out of order"),
        (lambda ls: ls[2].update(q_values=[0.0] * 3), "line 3: q_values must be a list of 62 numbers"),
        (lambda ls: ls[2].update(obs=ls[2]["obs"] + 1), "does not continue from step 1"),
        (lambda ls: ls[2].update(gripper_level=7), "line 3: gripper_level 7 does not match"),
        (lambda ls: ls[2].update(path=[[0.0, 0.0, 0.0]] * 31), "line 3: path must be a list of at most 30 points"),
        (lambda ls: ls[2].update(reward=4.0), "line 1: outcome.return is 12.0 but the steps' rewards add up to 11.0"),
        (lambda ls: ls[0]["outcome"].update(success=False), "line 1: outcome.success is false"),
        (lambda ls: ls[0].update(scene_digest="0" * 16), "line 1: scene_digest"),
        (lambda ls: ls[0]["scene"].update(step="wide"), "line 1: scene.step must be a number"),
        (lambda ls: ls[0].update(table_checksum="xyz"), "line 1: table_checksum must be 64"),
        (lambda ls: ls.append(ls[-1]), "line 7: more steps than the header's 5 actions"),
        (lambda ls: ls.pop(), "line 6: truncated: the header says 5 actions but the file ends after 4 steps"),
    ],
)
def test_bad_fields_are_refused_with_line_and_problem(sample: Path, tmp_path: Path, edit, expected: str) -> None:
    assert expected in refused(rewrite(sample, tmp_path / "bad.jsonl", edit))


def test_non_finite_and_nested_json_are_refused(sample: Path, tmp_path: Path) -> None:
    text = sample.read_text().splitlines(keepends=True)
    bad = tmp_path / "nan.jsonl"
    bad.write_text(text[0] + text[1].replace('"reward":-1.0', '"reward":NaN') + "".join(text[2:]))
    assert "line 2: corrupt JSON: NaN is not a number JSON allows" in refused(bad)
    big = tmp_path / "inf.jsonl"
    big.write_text(text[0] + text[1].replace('"reward":-1.0', '"reward":1e999') + "".join(text[2:]))
    assert "line 2: reward must be finite" in refused(big)
    deep = tmp_path / "deep.jsonl"
    deep.write_text(text[0] + "[" * 200_000 + "]" * 200_000 + "\n")
    assert "line 2: corrupt JSON" in refused(deep)
    dup = tmp_path / "dup.jsonl"
    dup.write_text(text[0] + text[1].replace('{"index":1', '{"index":1,"index":1') + "".join(text[2:]))
    assert "duplicate field 'index'" in refused(dup)


def test_truncation_anywhere_is_refused(sample: Path, tmp_path: Path) -> None:
    data = sample.read_bytes()
    cut = tmp_path / "cut.jsonl"
    for n in sorted({1, 10, len(data) // 3, len(data) // 2, len(data) - 200, len(data) - 1}):
        cut.write_bytes(data[:n])
        msg = refused(cut)
        assert "truncated" in msg or "not a uarm-tui replay" in msg, (n, msg)


def test_oversized_line_is_refused_before_parsing(sample: Path, tmp_path: Path) -> None:
    big = tmp_path / "big.jsonl"
    big.write_bytes(sample.read_bytes().splitlines(keepends=True)[0] + b"x" * (MAX_LINE_BYTES + 10) + b"\n")
    assert f"line 2: longer than {MAX_LINE_BYTES} bytes" in refused(big)


def test_files_that_are_not_replays(tmp_path: Path) -> None:
    cases = {
        "empty.jsonl": b"",
        "table.csv": b"episode,reward,actions\n1,-10,1\n",
        "junk.bin": bytes(range(256)) * 4,
        "other.json": b'{"format": "something", "version": 1}\n',
        "list.jsonl": b"[1, 2, 3]\n",
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        assert "line 1: " in refused(tmp_path / name) and "replay" in refused(tmp_path / name)
    assert refused(tmp_path).endswith("is a directory, not a replay file")
    assert refused(tmp_path / "missing.jsonl").endswith("no such file")


def test_interrupted_writes_and_dangling_links_are_named_as_such(sample: Path, tmp_path: Path) -> None:
    leftover = tmp_path / ".a.jsonl.tmp-1234abcd"
    leftover.write_bytes(sample.read_bytes())  # even complete bytes: the name says it was never committed
    assert refused(leftover).endswith("an interrupted write, not a replay")
    (tmp_path / "dangling.jsonl").symlink_to(tmp_path / "nowhere.jsonl")
    assert "symbolic link to nowhere" in refused(tmp_path / "dangling.jsonl")


def test_save_never_overwrites(sample: Path, tmp_path: Path) -> None:
    r = load_replay(sample)
    target = tmp_path / "a.jsonl"
    save_replay(target, r.header, r.steps)
    before = target.read_bytes()
    other = dict(r.header, created="2000-01-01T00:00:00+00:00")
    with pytest.raises(ReplayExistsError):
        save_replay(target, other, r.steps)
    assert target.read_bytes() == before
    save_replay(target, other, r.steps, overwrite=True)
    assert load_replay(target).header["created"] == "2000-01-01T00:00:00+00:00"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.jsonl"]  # no temporary leftovers


def test_save_refuses_what_load_would_refuse(sample: Path, tmp_path: Path) -> None:
    r = load_replay(sample)
    bad = dict(r.header, outcome=dict(r.header["outcome"], actions=4))
    with pytest.raises(UarmError, match="more steps than the header's 4 actions"):
        save_replay(tmp_path / "x.jsonl", bad, r.steps)
    assert not (tmp_path / "x.jsonl").exists()


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs POSIX signals")
def test_killed_save_leaves_no_replay(sample: Path, tmp_path: Path) -> None:
    """SIGKILL in the middle of writing: the target never appears, listings skip the leftover."""
    marker = tmp_path / "paused"
    target = tmp_path / "out" / "killed.jsonl"
    target.parent.mkdir()
    code = (
        "import sys; from uarm_tui.replay.format import load_replay, save_replay;"
        f"r = load_replay({str(sample)!r}); save_replay({str(target)!r}, r.header, r.steps)"
    )
    env = dict(os.environ, UARM_TUI_PAUSE_IN_SAVE=".jsonl", UARM_TUI_PAUSE_MARKER=str(marker), UARM_TUI_PAUSE_SECONDS="60")
    proc = subprocess.Popen([sys.executable, "-c", code], env=env)
    try:
        deadline = time.monotonic() + 60
        while not marker.exists():
            assert proc.poll() is None, "the save finished without pausing"
            assert time.monotonic() < deadline
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not target.exists()
    assert any(target.parent.iterdir())  # the partial temporary file is there...
    assert scan_replays(target.parent) == [] and list_replays(target.parent) == []  # ...and ignored


def test_header_describes_the_run(sample: Path) -> None:
    h = load_replay(sample).header
    assert h["format"] == FORMAT and h["version"] == VERSION
    assert h["scene"] == SCENE.to_dict() and h["scene_digest"] == SCENE.digest()
    assert h["learn"] == LearnConfig().to_dict()
    assert (h["seed"], h["episode"], h["agent"], h["greedy"], h["rng"]) == (1, 7, "qlearning", False, "uarm-tui:1:7")
