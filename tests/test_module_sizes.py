"""Small rooms (issue 30): no product file over 450 lines, the rooms split here under
their bounds, and no module docstring an essay (the reasoning lives in docs/)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "uarm_tui"
LIMIT = 450
SPLIT = {  # the rooms split out of physics.py, heatmap.py and robot.py, and their bound
    **{f"sim/{m}.py": 400 for m in ("physics", "rig", "probe", "bodies", "moves")},
    **{f"ui/widgets/{m}.py": 300 for m in ("heatmap", "heat_grid", "heat_compass", "heat_style")},
    **{f"commands/{m}.py": 300 for m in ("robot", "robot_checks", "robot_episode", "robot_listing", "robot_send")},
}
# where a module docstring keeps to a summary (other areas are tidied on their own branches)
DOCSTRING_AREAS = ("sim", "replay", "robot", "sweep", "hosting", "ui", "learn", "commands")
DOCSTRING_LINES = 24


def _lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def _name(path: Path) -> str:
    return path.relative_to(PACKAGE).as_posix()


def test_no_product_file_is_over_450_lines():
    big = {_name(p): _lines(p) for p in PACKAGE.rglob("*.py") if _lines(p) > LIMIT}
    assert big == {}


def test_the_split_rooms_keep_to_their_bounds():
    assert {name: _lines(PACKAGE / name) for name, bound in SPLIT.items() if _lines(PACKAGE / name) > bound} == {}


def test_module_docstrings_are_summaries_not_essays():
    files = [p for area in DOCSTRING_AREAS for p in (PACKAGE / area).rglob("*.py")]
    files += [p for p in PACKAGE.glob("*.py") if p.name != "settings.py"]
    long = {}
    for p in files:
        body = ast.parse(p.read_text(encoding="utf-8")).body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            n = len(str(body[0].value.value).splitlines())
            if n > DOCSTRING_LINES:
                long[_name(p)] = n
    assert long == {}
