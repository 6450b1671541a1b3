"""Bad input to train/test/solve: exit status 2, one line on stderr naming the culprit,
no traceback, and nothing written or overwritten."""

from __future__ import annotations

import dataclasses
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import run_cli
from uarm_tui.cli import main
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.storage import make_manifest, save_table
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState


def snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    """A valid table for the default scene and one for a scene with max_actions 50."""
    d = tmp_path_factory.mktemp("tables")
    out = {}
    for name, scene in (("good", SceneConfig()), ("other", dataclasses.replace(SceneConfig(), max_actions=50))):
        t = TrainingRun(PickPlaceEnv(scene), RunState(LearnConfig(), 0))
        for _ in t.episodes(budget=20):
            pass
        manifest = make_manifest(scene, t.learn, 0, "qlearning", dataclasses.asdict(t.progress), t.stop_reason)
        out[name] = save_table(d / f"{name}.npz", t.values, manifest)
    return out


def check_refused(capsys, work: Path, args: list[str], *words: str) -> str:
    before = snapshot(work)
    rc, out, err = run_cli(capsys, *args)
    assert rc == 2, (rc, err)
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("uarm-tui"), err
    for w in words:
        assert w in lines[0], lines[0]
    assert snapshot(work) == before, "a refused command wrote or changed files"
    return lines[0]


TRAIN = ["train", "--out-dir", "out", "--replays-dir", "out/replays", "--episodes", "3"]


def _write(path: Path, data: bytes | str) -> Path:
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path


@pytest.mark.parametrize("command", ["train", "test"])
@pytest.mark.parametrize(
    "make, words",
    [
        (lambda d, t: d / "nope.npz", ("nope.npz", "no such file")),
        (lambda d, t: d, ("is a directory",)),
        (lambda d, t: _write(d / "junk.npz", os.urandom(3000)), ("junk.npz", "not a valid .npz")),
        (lambda d, t: _write(d / "half.npz", t["good"].read_bytes()[:5000]), ("half.npz", "truncated")),
        (lambda d, t: _write(d / "cfg.npz", "[learn]\nepsilon = 0.2\n"), ("cfg.npz",)),
        (lambda d, t: _npz(d / "weights.npz", weights=np.ones(4)), ("weights.npz", "not a uarm-tui table")),
    ],
)
def test_bad_table_files(capsys, work, tables, command, make, words):
    path = make(work / "out", tables)
    args = TRAIN if command == "train" else ["test"]
    check_refused(capsys, work, [*args, "--table", str(path)], *words)


def _npz(path: Path, **arrays) -> Path:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return _write(path, buf.getvalue())


def test_table_for_another_scene(capsys, work, tables):
    other = str(tables["other"])
    check_refused(capsys, work, [*TRAIN, "--table", other, "--max-actions", "100"], "other.npz", "made for scene ")
    cfg = _write(work / "scene.toml", "[scene]\nmax_actions = 100\n")
    check_refused(capsys, work, ["test", "--table", other, "--config", str(cfg)], "other.npz", "not for the default scene")


@pytest.mark.parametrize(
    "flags, words",
    [
        (["--epsilon", "1.5"], ("--epsilon", "[0, 1]", "1.5")),
        (["--epsilon", "nan"], ("--epsilon", "finite")),
        (["--epsilon-decay", "-0.1"], ("--epsilon-decay", "[0, 1]")),
        (["--discount", "2"], ("--discount", "[0, 1]")),
        (["--learn-rate", "0"], ("--learn-rate", "(0, 1]")),
        (["--q-init", "1e9"], ("--q-init",)),
        (["--max-episodes", "0"], ("--max-episodes", "got 0")),
        (["--min-episodes", "-1"], ("--min-episodes",)),
        (["--max-actions", "0"], ("--max-actions",)),
        (["--episodes", "0"], ("--episodes", "got 0")),
        (["--seed", "-3"], ("--seed",)),
        (["--seed", "abc"], ("--seed", "abc")),
        (["--episodes", "2.5"], ("--episodes",)),
        (["--agent", "alphazero"], ("--agent", "alphazero")),
        (["--record-every", "0"], ("--record-every",)),
        (["--name", "../escape"], ("--name",)),
        (["--name", ".hidden"], ("--name",)),
        (["--log-level", "loud"], ("--log-level",)),
        (["--quiet", "--json"], ("--json",)),
        (["--bogus"], ("--bogus",)),
    ],
)
def test_bad_train_flags(capsys, work, flags, words):
    check_refused(capsys, work, [*TRAIN, *flags], *words)


@pytest.mark.parametrize(
    "flags, words",
    [
        (["--epsilon", "-1"], ("--epsilon",)),
        (["--episodes", "0"], ("--episodes",)),
        (["--seed", "-1"], ("--seed",)),
    ],
)
def test_bad_test_flags(capsys, work, tables, flags, words):
    check_refused(capsys, work, ["test", "--table", str(tables["good"]), *flags], *words)


BROKEN_CONFIGS = [
    # (file text, words in the message, commands that read the part that is broken)
    ("[learn\nepsilon = 0.1", ("invalid TOML",), ("train", "test", "solve")),
    ("[learning]\nepsilon = 0.1\n", ("unknown table [learning]",), ("train", "test", "solve")),
    ("learn = 3\n", ("learn",), ("train", "test", "solve")),
    ("[learn]\nepsilonn = 0.1\n", ("unknown key learn.epsilonn",), ("train", "test")),
    ("[learn]\nepsilon = 3\n", ("learn.epsilon", "[0, 1]"), ("train", "test")),
    ("[learn]\nmax_episodes = 'many'\n", ("learn.max_episodes",), ("train", "test")),
    ("[scene]\nmax_actions = 0\n", ("scene.max_actions",), ("train", "test", "solve")),
    ("[scene.object]\nx = 5.0\n", ("outside",), ("train", "test", "solve")),
    ("[scene]\nnonsense = 1\n", ("unknown key scene.nonsense",), ("train", "test", "solve")),
]


@pytest.mark.parametrize(
    "text, words, command",
    [(text, words, command) for text, words, commands in BROKEN_CONFIGS for command in commands],
)
def test_broken_config(capsys, work, tables, text, words, command):
    cfg = _write(work / "bad.toml", text)
    args = {"train": TRAIN, "test": ["test", "--table", str(tables["good"])], "solve": ["solve"]}[command]
    check_refused(capsys, work, [*args, "--config", str(cfg)], "bad.toml", *words)


def test_missing_config_file(capsys, work):
    check_refused(capsys, work, [*TRAIN, "--config", "nowhere.toml"], "nowhere.toml", "no such file")


def test_existing_outputs_are_not_overwritten_without_force(capsys, work):
    rc, out, err = run_cli(capsys, *TRAIN, "--json")
    assert rc == 0, err
    for suffix in (".npz", ".episodes.csv", ".log"):
        others = [p for p in (work / "out").iterdir() if p.name.startswith("seed0") and not p.name.endswith(suffix)]
        hidden = {p: p.read_bytes() for p in others}
        for p in others:
            p.rename(p.with_name("_" + p.name))  # only the file with this suffix remains in the way
        check_refused(capsys, work, [*TRAIN, "--name", "seed0"], f"seed0{suffix}", "already exists", "--force")
        for p, data in hidden.items():
            p.with_name("_" + p.name).rename(p)
            assert p.read_bytes() == data
    rc, out, err = run_cli(capsys, *TRAIN, "--force", "--episodes", "5", "--json")
    assert rc == 0 and json.loads(out)["total_episodes"] == 5


def test_a_default_name_that_exists_moves_on_to_the_next_free_one(capsys, work):
    """The README's main command works twice: without --name, an existing seed0.*
    is left alone and the run writes seed0-2.*, then seed0-3.*, and says where."""
    tables = []
    for _ in range(3):
        rc, out, err = run_cli(capsys, *TRAIN, "--json")
        assert rc == 0, err
        tables.append(json.loads(out)["table"])
    assert [Path(t).name for t in tables] == ["seed0.npz", "seed0-2.npz", "seed0-3.npz"]
    for stem in ("seed0", "seed0-2", "seed0-3"):
        assert all((work / "out" / f"{stem}{s}").is_file() for s in (".npz", ".episodes.csv", ".log"))
    rc, out, err = run_cli(capsys, *TRAIN)
    assert rc == 0 and "seed0-4.npz" in err and "seed0-4.npz" in out


def test_an_empty_name_is_refused(capsys, work):
    check_refused(capsys, work, [*TRAIN, "--name", ""], "--name", "plain file stem")


def test_out_dir_that_is_a_file(capsys, work):
    _write(work / "out" / "file", "x")
    check_refused(capsys, work, [*TRAIN, "--out-dir", "out/file"], "out/file", "not a directory")


def test_existing_test_record_is_not_overwritten(capsys, work, tables):
    target = _write(work / "out" / "mine.jsonl", "keep me")
    check_refused(capsys, work, ["test", "--table", str(tables["good"]), "--record", str(target)], "mine.jsonl", "--force")


def test_errors_through_the_real_executable(tmp_path):
    """Via ``python -m uarm_tui``: the same one line and status 2, no traceback."""
    junk = _write(tmp_path / "junk.npz", b"PK\x03\x04 not really a zip")
    for args, word in ((["test", "--table", str(junk)], "junk.npz"), (["train", "--epsilon", "7"], "--epsilon")):
        p = subprocess.run([sys.executable, "-m", "uarm_tui", *args], cwd=tmp_path, capture_output=True, text=True)
        assert p.returncode == 2
        assert p.stdout == "" and "Traceback" not in p.stderr
        assert len(p.stderr.strip().splitlines()) == 1 and word in p.stderr
    assert sorted(x.name for x in tmp_path.iterdir()) == ["junk.npz"]
