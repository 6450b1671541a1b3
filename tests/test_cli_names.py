"""Output names follow the scene and ``--name`` (issue 20), and a table of another
scene is refused by name, pointing at the tables of the scene asked for."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cli_helpers import run_cli

ROOT = Path(__file__).resolve().parents[1]


def names(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir()) if directory.is_dir() else []


def fine_config(work: Path) -> Path:
    (work / "scenes").mkdir(exist_ok=True)
    return Path(shutil.copy(ROOT / "scenes" / "fine.toml", work / "scenes" / "fine.toml")).relative_to(work)


def test_a_scene_file_names_the_outputs(capsys, work):
    config = fine_config(work)
    rc, out, err = run_cli(capsys, "train", "--config", str(config), "--seed", "0", "--episodes", "2", "--quiet")
    assert rc == 0, err
    assert names(work / "saved_tables") == ["fine-seed0.episodes.csv", "fine-seed0.log", "fine-seed0.npz"]
    assert names(work / "replays") == ["fine-seed0-ep00002-test.jsonl"]


def test_name_names_the_replays_too(capsys, work):
    config = fine_config(work)
    rc, out, err = run_cli(capsys, "train", "--config", str(config), "--episodes", "2", "--name", "transfer", "--quiet")
    assert rc == 0, err
    assert names(work / "saved_tables") == ["transfer.episodes.csv", "transfer.log", "transfer.npz"]
    assert names(work / "replays") and all(n.startswith("transfer-") for n in names(work / "replays"))


def test_the_default_scene_keeps_its_names(capsys, work):
    for _ in range(2):
        rc, out, err = run_cli(capsys, "train", "--seed", "0", "--episodes", "2", "--quiet")
        assert rc == 0, err
    assert [n for n in names(work / "saved_tables") if n.endswith(".npz")] == ["seed0-2.npz", "seed0.npz"]
    assert names(work / "replays") == ["seed0-ep00002-test-2.jsonl", "seed0-ep00002-test.jsonl"]


def test_testing_another_scene_names_both_scenes_and_the_tables_that_exist(capsys, work):
    """`test --config scenes/fine.toml` right after training fine: the default table
    is of the default scene, and the fine table is named; no bare hash."""
    config = fine_config(work)
    (work / "saved_tables").mkdir()
    shutil.copy(ROOT / "saved_tables" / "default.npz", work / "saved_tables" / "default.npz")
    rc, out, err = run_cli(capsys, "train", "--config", str(config), "--episodes", "2", "--quiet")
    assert rc == 0, err
    rc, out, err = run_cli(capsys, "test", "--config", str(config))
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "saved_tables/default.npz: made for the default scene, not for scenes/fine.toml" in err
    assert "tables of scenes/fine.toml: saved_tables/fine-seed0.npz (pass --table PATH)" in err
    assert "table scene" not in err


def test_with_no_table_of_the_scene_it_says_how_to_train_one(capsys, work):
    config = fine_config(work)
    rc, out, err = run_cli(capsys, "test", "--config", str(config))
    assert rc == 2 and "made for the default scene, not for scenes/fine.toml" in err
    assert "no table of scenes/fine.toml in saved_tables/ yet (train one: uarm-tui train --config scenes/fine.toml)" in err


FEATURES = """[scene]
observation = "features"

[learn.network]
hidden_units = 8
batch_size = 8
learning_starts = 16
replay_size = 500
"""


def test_naming_the_tables_of_a_scene_reads_manifests_only_never_torch(capsys, work):
    """Issue 32: with a DQN table in saved_tables/, the one-line refusal took 10 s,
    because listing the tables of the scene loaded each one (a DQN's loads torch)."""
    pytest.importorskip("torch")
    (work / "scenes").mkdir()
    (work / "scenes" / "feat.toml").write_text(FEATURES)
    rc, out, err = run_cli(capsys, "train", "--config", "scenes/feat.toml", "--agent", "dqn", "--episodes", "1",
                           "--no-replays", "--quiet")
    assert rc == 0, err
    dqn = [n for n in names(work / "saved_tables") if n.endswith(".npz")]
    assert len(dqn) == 1 and "dqn" in dqn[0]
    shutil.copy(ROOT / "saved_tables" / "default.npz", work / "saved_tables" / "seed0.npz")
    script = (
        "import sys\n"
        "from uarm_tui.cli import main\n"
        "rc = main(['test', '--table', 'saved_tables/seed0.npz', '--config', 'scenes/feat.toml'])\n"
        "print(rc, 'torch' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", script], cwd=work, capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["2", "False"], (done.stdout, done.stderr)
    assert done.stderr.count("\n") == 1
    # the DQN table was read (its manifest) and named as the scene's table
    assert f"tables of scenes/feat.toml: saved_tables/{dqn[0]} (pass --table PATH)" in done.stderr
