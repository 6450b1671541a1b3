"""docs/architecture.md's map names every module of ``uarm_tui/learn`` (issue 30: it had
left out ``actors/``, ``function_values``, ``network_config`` and ``novelty``)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _map_of_learn() -> str:
    """The lines of learn/ in docs/architecture.md's drawing of the layers (its first
    fenced block), from ``uarm_tui/learn/`` to the next package."""
    drawing = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8").split("```")[1]
    return drawing[drawing.index("uarm_tui/learn/"):drawing.index("uarm_tui/sim/")]


def test_the_map_names_every_module_of_learn():
    drawing = _map_of_learn()
    named = set(re.findall(r"([\w]+(?:\.py|/))", drawing))
    learn = ROOT / "uarm_tui" / "learn"
    missing = []
    for path in sorted(learn.rglob("*.py")):
        if path.name == "__init__.py":
            if path.parent != learn and f"{path.parent.name}/" not in named:
                missing.append(f"{path.parent.relative_to(learn)}/")
            continue
        if path.name not in named:
            missing.append(str(path.relative_to(learn)))
    assert missing == [], f"docs/architecture.md's map of learn/ leaves out {missing}"
