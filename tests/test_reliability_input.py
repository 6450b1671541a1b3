"""Hostile input at the command line: every flag and every TOML key is validated with
its valid range in the message, and every kind of wrong path (a directory, a device,
a dangling link, a pipe, a temporary file) gets one clear line and exit status 2.

The flags and keys are enumerated from the parsers and the config dataclasses, so a
new flag or key without validation fails here.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import typing
from pathlib import Path

import pytest

from uarm_tui.cli import build_parser
from uarm_tui.commands.common import MAX_ACTIONS_RANGE
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig, load_learn
from uarm_tui.settings import Range
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import load_scene
from cli_helpers import cli

REPO = Path(__file__).resolve().parents[1]
TABLE = REPO / "saved_tables" / "default.npz"
REPLAY = REPO / "replays" / "default-test.jsonl"




def refused(args: list[str], *words: str) -> str:
    rc, out, err = cli(*args)
    assert rc == 2, (args, rc, err)
    assert out == "", out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uarm-tui"), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# --- every flag -------------------------------------------------------------------------------
def _subparsers():
    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    return sub.choices


def numeric_flags() -> list[tuple[str, str, Range | None, bool]]:
    out = []
    for command, sp in _subparsers().items():
        for action in sp._actions:
            valid = getattr(action.type, "valid", "none")
            if valid != "none":
                out.append((command, action.option_strings[0], valid, action.type.integer))
    return out


NUMERIC = numeric_flags()


def test_every_flag_that_takes_a_number_is_range_checked():
    """No flag parses numbers with a bare int/float (which would accept any value)."""
    for command, sp in _subparsers().items():
        for action in sp._actions:
            assert action.type not in (int, float), f"{command} {action.option_strings}: use common.number_type"
    flags = {(c, f) for c, f, _, _ in NUMERIC}
    for expected in [("train", "--seed"), ("train", "--episodes"), ("train", "--epsilon"), ("train", "--learn-rate"),
                     ("train", "--discount"), ("train", "--record-every"), ("train", "--max-actions"),
                     ("test", "--episodes"), ("test", "--epsilon"), ("test", "--seed"), ("solve", "--max-actions"), ("tui", "--seed")]:
        assert expected in flags


def _bad_values(valid: Range | None, integer: bool) -> list[str]:
    values = ["abc", "", "nan", "inf", "-inf", "1" * 5000]
    if integer:
        values += ["2.5", "1e3"]
    if valid is not None and valid.lo is not None:
        values.append(repr(valid.lo) if valid.lo_open else str(int(valid.lo) - 1 if integer else valid.lo - 0.5))
    if valid is not None and valid.hi is not None:
        values.append(str(int(valid.hi) + 1) if integer else str(valid.hi * 2 + 1))
    return values


@pytest.mark.parametrize("command, flag, valid, integer", NUMERIC, ids=[f"{c}{f}" for c, f, _, _ in NUMERIC])
def test_bad_values_of_each_numeric_flag_name_the_flag_and_its_range(work, command, flag, valid, integer):
    prefix = {"test": ["test", "--table", str(TABLE)]}.get(command, [command])
    for value in _bad_values(valid, integer):
        line = refused([*prefix, f"{flag}={value}"], flag)
        if valid is not None:
            assert str(valid) in line, line
        assert len(line) < 300
    assert list(work.iterdir()) == [work / "out"]  # nothing written


def test_help_states_each_range_readably():
    for command, sp in _subparsers().items():
        text = sp.format_help()
        assert "e+0" not in text and "e+1" not in text, command
    for command, flag, valid, _ in NUMERIC:
        sp = _subparsers()[command]
        (action,) = [a for a in sp._actions if flag in a.option_strings]
        if valid is not None:
            assert str(valid) in (action.help or ""), (command, flag)


@pytest.mark.parametrize(
    "valid, text",
    [
        (Range(1, 100_000_000), "[1, 100000000]"),
        (Range(-1e6, 1e6), "[-1000000, 1000000]"),
        (Range(0.0, 1.0, lo_open=True), "(0, 1]"),
        (Range(0.0, 1.0, True, True), "(0, 1)"),
        (Range(1, None), ">= 1"),
        (Range(0.0, None, lo_open=True), "> 0"),
        (Range(None, 5), "<= 5"),
        (Range(1e-6, 0.5), "[1e-06, 0.5]"),
        (Range(0, 2**32 - 1), "[0, 4294967295]"),
    ],
)
def test_range_formatting(valid, text):
    assert str(valid) == text


def test_max_actions_flag_range_is_the_scene_keys():
    f = {f.name: f for f in dataclasses.fields(SceneConfig)}["max_actions"]
    assert f.metadata["range"] == MAX_ACTIONS_RANGE


@pytest.mark.parametrize(
    "args, words",
    [
        (["train", "--agent", "alphazero"], ("--agent", "alphazero", "qlearning")),
        (["train", "--log-level", "loud"], ("--log-level", "debug")),
        (["train", "--name", "a/b"], ("--name",)),
        (["train", "--name", "x.npz"], ("--name", ".npz")),
        (["train", "--nonsense"], ("--nonsense",)),
        (["test", "--table"], ("--table",)),
        (["replay"], ("replay",)),
    ],
)
def test_other_bad_flags(work, args, words):
    refused(args, *words)


# --- every TOML key ---------------------------------------------------------------------------
def config_fields(cls: type, prefix: str) -> list[tuple[str, Any, Range | None, bool]]:
    """(TOML key path, type hint, range, is a table) for every field, nested ones too."""
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        name = f"{prefix}.{f.name}"
        if dataclasses.is_dataclass(hint):
            out.append((name, hint, None, True))
            out += config_fields(hint, name)
        else:
            out.append((name, hint, f.metadata.get("range"), False))
    return out


Any = typing.Any
KEYS = config_fields(SceneConfig, "scene") + config_fields(LearnConfig, "learn")
TABLES = ["scene", "learn"] + [k for k, _, _, table in KEYS if table]


def _toml(key: str, value: str) -> str:
    table, name = key.rsplit(".", 1)
    return f"[{table}]\n{name} = {value}\n"


def _load(path: Path, key: str) -> None:
    (load_scene if key.startswith("scene") else load_learn)(path)


@pytest.mark.parametrize("table", TABLES)
def test_an_unknown_key_in_any_table_is_named(tmp_path, table):
    p = tmp_path / "c.toml"
    p.write_text(f"[{table}]\nbogus_key = 1\n")
    with pytest.raises(UarmError, match=f"unknown key {table}.bogus_key") as info:
        _load(p, table)
    assert str(p) in str(info.value)


@pytest.mark.parametrize("key, hint, valid, table", [k for k in KEYS if not k[3]], ids=[k[0] for k in KEYS if not k[3]])
def test_a_wrong_type_or_range_for_any_key_is_named(tmp_path, key, hint, valid, table):
    p = tmp_path / "c.toml"
    p.write_text(_toml(key, '"text"'))
    with pytest.raises(UarmError, match=key.replace(".", r"\.")):
        _load(p, key)
    if valid is not None:
        bad = (valid.lo - 1) if valid.lo is not None else (valid.hi + 1)
        integer = typing.get_origin(hint) is None and hint is int
        p.write_text(_toml(key, str(int(bad)) if integer else repr(float(bad))))
        with pytest.raises(UarmError) as info:
            _load(p, key)
        assert key in str(info.value) and str(valid) in str(info.value), str(info.value)
    for special in ("nan", "inf"):
        p.write_text(_toml(key, special if typing.get_origin(hint) is not tuple else f"[{special}, 0.0]"))
        with pytest.raises(UarmError):
            _load(p, key)


def test_unknown_tables_and_keys_via_the_cli(work):
    for text, words in (
        ("[scen]\nstep = 0.02\n", ("unknown table [scen]",)),
        ("[learn]\nepsilno = 0.1\n", ("unknown key learn.epsilno", "known keys", "epsilon")),
        ("[scene.object]\nmas = 1.0\n", ("unknown key scene.object.mas",)),
        ("[learn]\nlearn_rate = 0\n", ("learn.learn_rate", "(0, 1]")),
    ):
        (work / "c.toml").write_text(text)
        for command in ("train", "solve"):
            if command == "solve" and text.startswith("[learn]"):
                continue
            refused([command, "--config", "c.toml", "--out-dir", "out"][: 3 if command == "solve" else 5], "c.toml", *words)


def test_load_scene_refuses_an_unknown_table(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[scen]\nmax_actions = 5\n")
    with pytest.raises(UarmError, match="unknown table"):
        load_scene(p)


# --- every kind of wrong path ------------------------------------------------------------------
@pytest.fixture
def odd_paths(work):
    """name -> a path that is no regular file (or no directory), and a word the message must contain."""
    (work / "adir").mkdir()
    (work / "dangling.npz").symlink_to(work / "missing.npz")
    (work / "loop.npz").symlink_to(work / "loop.npz")
    os.mkfifo(work / "pipe.npz")
    (work / ".seed0.npz.tmp-abcd1234").write_bytes(TABLE.read_bytes())  # a complete copy, but a temporary name
    paths = {
        "directory": (work / "adir", "directory"),
        "dangling link": (work / "dangling.npz", "symbolic link to nowhere"),
        "link loop": (work / "loop.npz", "loop.npz"),
        "pipe": (work / "pipe.npz", "not a regular file"),
        "/dev/null": (Path("/dev/null"), "not a regular file"),
    }
    if Path("/dev/full").exists():
        paths["/dev/full"] = (Path("/dev/full"), "not a regular file")
    return paths


@pytest.mark.parametrize("command", ["test", "train", "tui"])
def test_table_paths(work, odd_paths, command):
    extra = {"train": ["--out-dir", "out"], "tui": []}.get(command, [])
    for name, (path, word) in odd_paths.items():
        refused([command, "--table", str(path), *extra], str(path), word)
    refused([command, "--table", ".seed0.npz.tmp-abcd1234", *extra], "temporary file")
    refused([command, "--table", "nowhere.npz", *extra], "nowhere.npz", "no such file")


@pytest.mark.parametrize("command", ["train", "test", "solve"])
def test_config_paths(work, odd_paths, command):
    prefix = {"test": ["test", "--table", str(TABLE)], "train": ["train", "--out-dir", "out"]}.get(command, [command])
    for name, (path, word) in odd_paths.items():
        refused([*prefix, "--config", str(path)], str(path), word)


def test_replay_paths(work, odd_paths):
    for name, (path, word) in odd_paths.items():
        if name in ("dangling link", "link loop"):
            refused(["replay", str(path), "--print"], str(path))  # the replay helper's wording
        else:
            refused(["replay", str(path), "--print"], str(path), word if name != "directory" else "directory")
    refused(["replay", "--list", "/dev/null"], "/dev/null", "not a directory")
    refused(["replay", "--list", "dangling.npz"], "dangling.npz")


def test_output_directory_paths(work, odd_paths):
    (work / "afile").write_text("x")
    for bad, word in (("afile", "not a directory"), ("/dev/null", "not a directory"), ("dangling.npz", "symbolic link to nowhere"),
                      ("pipe.npz", "not a directory")):
        refused(["train", "--out-dir", bad, "--episodes", "1"], bad, word)
        refused(["train", "--out-dir", "out", "--replays-dir", bad, "--episodes", "1"], bad, word)
    assert list((work / "out").iterdir()) == []


def test_record_paths(work, odd_paths):
    for name, (path, word) in odd_paths.items():
        if name == "link loop":
            continue
        refused(["test", "--table", str(TABLE), "--record", str(path), "--force"], str(path))
    assert sorted(p.name for p in (work / "adir").iterdir()) == []


def test_output_names_that_are_odd_files_are_refused_before_training(work):
    (work / "out" / "seed0.npz").mkdir()
    refused(["train", "--out-dir", "out", "--episodes", "1"], "seed0.npz", "directory")
    os.rmdir(work / "out" / "seed0.npz")
    (work / "out" / "seed0.episodes.csv").symlink_to(work / "nowhere")
    refused(["train", "--out-dir", "out", "--episodes", "1", "--force"], "seed0.episodes.csv", "symbolic link to nowhere")
    (work / "out" / "seed0.episodes.csv").unlink()
    os.mkfifo(work / "out" / "seed0.log")
    refused(["train", "--out-dir", "out", "--episodes", "1", "--force"], "seed0.log", "not a regular file")


def test_the_real_executable_gives_one_line_for_a_device_and_a_directory(tmp_path):
    for args in (["test", "--table", "/dev/null"], ["test", "--table", str(tmp_path)], ["solve", "--config", "/dev/null"],
                 ["train", "--seed", "x"]):
        p = subprocess.run([sys.executable, "-m", "uarm_tui", *args], cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert p.returncode == 2 and p.stdout == "", p
        assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr
