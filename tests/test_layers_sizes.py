"""The rooms split for issue 30 stay small: one run object, the train command and the
training screen with its session (line counts of the product files)."""

from __future__ import annotations

from pathlib import Path

import pytest

PACKAGE = Path(__file__).parents[1] / "uarm_tui"

BOUNDS = {
    "commands/train.py": 200,
    "ui/models/session.py": 450,
    "learn/run.py": 450,
    **{f"ui/screens/{p.name}": 300 for p in (PACKAGE / "ui" / "screens").glob("training*.py")},
}


@pytest.mark.parametrize("path", sorted(BOUNDS))
def test_the_file_stays_under_its_bound(path: str) -> None:
    lines = (PACKAGE / path).read_text().count("\n")
    assert lines <= BOUNDS[path], f"{path}: {lines} lines, more than {BOUNDS[path]}"


def test_the_trainer_is_gone_and_the_screen_has_its_parts() -> None:
    assert not (PACKAGE / "learn" / "trainer.py").exists()
    parts = {p.name for p in (PACKAGE / "ui" / "screens").glob("training_*.py")}
    assert {"training_panels.py", "training_tables.py", "training_learners.py", "training_qstar.py"} <= parts
