"""Nothing outside the registry (learn/agents/__init__.py) names a learner: every list,
choice and default of learner names comes from it (issue 30, "Done when")."""

from __future__ import annotations

import ast
from pathlib import Path

import uarm_tui
from uarm_tui.learn.agents import LEARNERS

PACKAGE = Path(uarm_tui.__file__).resolve().parent
OWNERS = "learn/agents/"  # the registry and the learners' own ``name = "..."``
# (module, literal): a string that spells a learner's name without naming the learner
ALLOWED = {
    # a scene's layout mode ("fixed" or "random"), not the random learner; sim imports nothing from learn
    ("sim/config.py", "random"),
    # the storage kind written in every dqn table file (values_kind): the files' word, kept as saved
    ("learn/function_values.py", "dqn"),
}


def literals_naming_a_learner(path: Path, names: set[str]) -> list[tuple[int, str]]:
    """Every string literal of ``path`` (read by ``ast``) that is exactly a learner's name."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    return sorted(
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names
    )


def _scan() -> dict[str, list[tuple[int, str]]]:
    names = set(LEARNERS)
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        hits = literals_naming_a_learner(path, names)
        if hits:
            found[rel] = hits
    return found


def test_no_product_module_outside_the_registry_names_a_learner():
    offenders = [
        f"uarm_tui/{rel}:{line}: {value!r}"
        for rel, hits in _scan().items()
        if not rel.startswith(OWNERS)
        for line, value in hits
        if (rel, value) not in ALLOWED
    ]
    assert not offenders, "learner names outside learn/agents/ (take them from the registry):\n" + "\n".join(offenders)


def test_the_scan_sees_every_learner_where_it_is_named():
    """The scanner is real: each registered name is found in the registry, and the
    allow-list holds no entry that no longer matches anything."""
    found = _scan()
    registry = {value for _, value in found["learn/agents/__init__.py"]}
    assert registry == set(LEARNERS)
    still_there = {(rel, value) for rel, hits in found.items() for _, value in hits}
    assert ALLOWED <= still_there, ALLOWED - still_there


def test_a_literal_in_a_new_module_would_be_caught(tmp_path):
    source = tmp_path / "somewhere.py"
    source.write_text('DEFAULT = "sarsa"\nHELP = "sarsa is fine in prose"\ndef f(a="dqn"): return f"{a}"\n')
    assert literals_naming_a_learner(source, set(LEARNERS)) == [(1, "sarsa"), (3, "dqn")]
