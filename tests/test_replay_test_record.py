"""``uarm-tui test --epsilon X --record``: the replay names the test's own generator,
so ``replay --verify`` reproduces its exploratory choices."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uarm_tui.cli import main


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out + out.err


@pytest.mark.parametrize("seed, force", [(0, False), (3, True)])
def test_an_exploring_test_recording_verifies(capsys, monkeypatch, tmp_path: Path, seed: int, force: bool) -> None:
    monkeypatch.chdir(tmp_path)  # no saved_tables/ here: the shipped (packaged) table is tested
    path = tmp_path / "explore.jsonl"
    if force:
        path.write_text("an older file\n")
    flags = ["--force"] if force else []
    code, out = cli(capsys, "test", "--epsilon", "0.5", "--seed", str(seed), "--episodes", "2", "--record", str(path), "--quiet", *flags)
    assert code == 0, out
    header = json.loads(path.read_text().splitlines()[0])
    assert header["rng"] == f"uarm-tui-test:{seed}:1" and not header["greedy"]
    assert header["outcome"]["explorations"] > 0  # otherwise the generator would not be put to the test
    code, out = cli(capsys, "replay", str(path), "--verify")
    assert code == 0 and "OK" in out, out
