"""A run's settings are worked out in one pass from the table's manifest, and the
table's arrays are loaded once, afterwards (commands/run_settings.py)."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest

from cli_helpers import cli
from uarm_tui.cli import build_parser
from uarm_tui.commands import run_settings
from uarm_tui.errors import UarmError
from uarm_tui.learn import storage

SHIPPED = Path(__file__).parents[1] / "saved_tables" / "default.npz"


def _args(*argv: str):
    return build_parser().parse_args(["train", *argv])


def _no_arrays(monkeypatch) -> None:
    def refuse(*a, **k):
        raise AssertionError("the table's arrays were read while working out the settings")

    monkeypatch.setattr(storage, "load_table", refuse)


def test_the_settings_of_a_resumed_table_need_none_of_its_arrays(monkeypatch) -> None:
    reference = storage.load_table(SHIPPED)  # what the whole file says, read the old way
    _no_arrays(monkeypatch)
    s = run_settings.resolve_settings(_args("--table", str(SHIPPED), "--episodes", "7"))
    assert (s.scene, s.learn.to_dict() | {"max_episodes": 0}) == (reference.scene, reference.learn.to_dict() | {"max_episodes": 0})
    assert s.learn.max_episodes == max(reference.learn.max_episodes, reference.progress["episodes"] + 7)
    assert (s.seed, s.learner_name, s.budget, s.view_chosen) == (reference.seed, reference.agent, 7, True)
    assert s.table is not None and s.table.episodes == reference.progress["episodes"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.seed = 1  # type: ignore[misc]


def test_flags_override_the_manifest_and_a_new_run_has_no_table() -> None:
    s = run_settings.resolve_settings(_args("--table", str(SHIPPED), "--seed", "5", "--agent", "sarsa"))
    assert (s.seed, s.learner_name) == (5, "sarsa")
    new = run_settings.resolve_settings(_args("--agent", "dqn"))
    assert new.table is None and run_settings.load_resumed(new) is None
    assert (new.learner_name, new.scene.observation, new.view_chosen, new.budget) == ("dqn", "features", False, None)


def test_a_table_at_its_maximum_is_refused_before_its_arrays_are_read(monkeypatch) -> None:
    episodes = storage.load_manifest(SHIPPED)[0]["progress"]["episodes"]
    _no_arrays(monkeypatch)
    rc, _, err = cli("train", "--table", str(SHIPPED), "--max-episodes", str(episodes), "--no-replays")
    assert rc == 2 and f"already trained {episodes:,} episodes, the maximum" in err and "Traceback" not in err


def test_the_table_is_loaded_once_after_the_settings_and_must_not_have_changed(tmp_path, monkeypatch) -> None:
    table = tmp_path / "t.npz"
    shutil.copyfile(SHIPPED, table)
    s = run_settings.resolve_settings(_args("--table", str(table)))
    calls = []
    real = storage.load_table
    monkeypatch.setattr(storage, "load_table", lambda p, *a: calls.append(p) or real(p, *a))
    loaded = run_settings.load_resumed(s)
    assert calls == [table] and loaded is not None and loaded.manifest == s.table.manifest
    changed = dataclasses.replace(s, table=dataclasses.replace(s.table, manifest=dict(s.table.manifest, seed=99)))
    with pytest.raises(UarmError, match="changed while it was being read"):
        run_settings.load_resumed(changed)
