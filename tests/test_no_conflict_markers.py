"""No file of the project keeps a merge's conflict markers (a map once did, unnoticed)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parents[1]
MARKER = re.compile(r"^(<{7}|>{7}) |^={7}$", re.M)


def test_no_conflict_markers_in_code_docs_or_scenes():
    files = [p for pattern in ("uarm_tui/**/*.py", "tests/**/*.py", "bench/*.py", "docs/*.md", "*.md", "scenes/*.toml", "*.toml")
             for p in ROOT.glob(pattern)]
    assert len(files) > 50
    bad = [str(p.relative_to(ROOT)) for p in files if MARKER.search(p.read_text(encoding="utf-8", errors="replace"))]
    assert not bad, f"merge conflict markers in {bad}"
