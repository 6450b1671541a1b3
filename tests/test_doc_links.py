"""Every markdown link of README.md and docs/*.md to a local file resolves, and so does its
#anchor: a heading of that file, as GitHub spells heading anchors. Moving text between the
README and the docs must not leave a link pointing nowhere."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^()\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~)")


def prose(text: str) -> str:
    """The text outside fenced code blocks and inline code, where a link is a link."""
    kept, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        if not fenced:
            kept.append(re.sub(r"`[^`]*`", "``", line))
    return "\n".join(kept)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: markup dropped, lower case, punctuation removed, spaces as hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = text.replace("\\", "").lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    found = set()
    fenced = False
    for line in path.read_text(encoding="utf-8").splitlines():
        if FENCE.match(line.lstrip()):
            fenced = not fenced
        m = None if fenced else re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = slug(m[1])
            n = seen.get(base, 0)
            found.add(base if n == 0 else f"{base}-{n}")
            seen[base] = n + 1
    return found


def local_links(path: Path) -> list[str]:
    return [t for t in LINK.findall(prose(path.read_text(encoding="utf-8")))
            if not re.match(r"[a-z][a-z0-9+.-]*:", t)]  # http:, https:, mailto: are not local


def test_the_slug_rule_on_headings_of_this_project():
    assert slug("`NAME.npz`: the Q-table") == "namenpz-the-q-table"
    assert slug("The distance to Q\\*") == "the-distance-to-q"
    assert slug("Parallel actors: one run on several cores") == "parallel-actors-one-run-on-several-cores"
    assert slug("`NAME.optimum.csv`: the distance to Q* (with `--qstar-every N`)") == \
        "nameoptimumcsv-the-distance-to-q-with---qstar-every-n"


def test_a_broken_link_is_found(tmp_path):
    doc = tmp_path / "a.md"
    (tmp_path / "b.md").write_text("# Title\n\n## A part\n")
    doc.write_text("[ok](b.md#a-part) [gone](c.md) [bad anchor](b.md#no-part) `[code](x.md)`\n```\n[fenced](y.md)\n```\n")
    assert broken(doc) == ["c.md", "b.md#no-part"]


def broken(path: Path) -> list[str]:
    bad = []
    for target in local_links(path):
        file_part, _, anchor = target.partition("#")
        dest = path if not file_part else (path.parent / unquote(file_part))
        if not dest.exists():
            bad.append(target)
        elif anchor and dest.suffix == ".md" and unquote(anchor) not in anchors(dest):
            bad.append(target)
    return bad


@pytest.mark.parametrize("path", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_local_link_resolves(path):
    assert broken(path) == []
