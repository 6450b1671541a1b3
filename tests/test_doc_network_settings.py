"""docs/learners.md's [learn.network] table states every setting with its real default."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from uarm_tui.learn.network_config import NetworkConfig

DOC = Path(__file__).parents[1] / "docs" / "learners.md"


def documented_defaults() -> dict[str, str]:
    text = DOC.read_text()
    table = text[text.index("`[learn.network]` (a sub-table"):]
    rows = {}
    for line in table.splitlines()[2:]:
        if not line.startswith("|"):
            if rows:
                break
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        for key in re.findall(r"`([a-z_]+)`", cells[0]):
            rows[key] = cells[1]
    return rows


def shown(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'`"{value}"`'
    return f"{value:,}" if isinstance(value, int) else f"{value:g}"


def test_every_network_setting_is_in_the_table_with_its_default():
    docs = documented_defaults()
    fields = [f for f in dataclasses.fields(NetworkConfig)]
    missing = [f.name for f in fields if f.name not in docs]
    assert not missing, f"docs/learners.md's [learn.network] table lacks {missing}"
    for f in fields:
        want = shown(f.default)
        cell = docs[f.name]
        if "," in cell and f.name in ("priority_alpha", "priority_beta"):
            cell = cell.split(",")[("priority_alpha", "priority_beta").index(f.name)].strip()
        assert cell == want, f"{f.name}: docs say {cell!r}, the default is {want!r}"
