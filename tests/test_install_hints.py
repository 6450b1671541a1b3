"""Every hint for a missing extra names both installs: from the package index and from a checkout
(`pip install '.[deep]'`), since a user who ran `pip install .` has no uarm-tui on an index."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from cli_helpers import cli
from uarm_tui.errors import install_hint
from uarm_tui.settings import tomllib

ROOT = Path(__file__).resolve().parents[1]
EXTRAS = sorted(set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]) - {"test"})


def both(text: str, extra: str) -> bool:
    return f"pip install 'uarm-tui[{extra}]'" in text and f"pip install '.[{extra}]'" in text


def test_the_hint_of_every_extra_names_the_index_and_the_checkout():
    assert EXTRAS == ["deep", "plot", "ray", "robot"]
    for extra in EXTRAS:
        assert both(install_hint(extra), extra)
    assert install_hint("deep") == "pip install 'uarm-tui[deep]' (in a checkout: pip install '.[deep]')"


def test_no_module_spells_an_install_command_of_its_own():
    """Every hint goes through install_hint: a literal elsewhere would be a hint that can drift."""
    own = []
    for path in sorted((ROOT / "uarm_tui").rglob("*.py")):
        if path.name == "errors.py" and path.parent.name == "uarm_tui":
            continue
        own += [f"{path.relative_to(ROOT)}: {m}" for m in re.findall(r"pip install '[^']*'", path.read_text())]
    assert own == []


def test_each_missing_extra_is_named_with_both_installs(monkeypatch):
    from uarm_tui.learn.function_values import INSTALL_HINT as DEEP
    from uarm_tui.robot.serial_link import INSTALL_HINT as ROBOT
    from uarm_tui.hosting.ray_connection import RAY_CLIENT_INSTALL, RAY_INSTALL
    from uarm_tui.sweep.figures import PLOT_INSTALL

    for text, extra in ((DEEP, "deep"), (ROBOT, "robot"), (RAY_INSTALL, "ray"), (RAY_CLIENT_INSTALL, "ray"),
                        (PLOT_INSTALL, "plot")):
        assert both(text, extra), text
    monkeypatch.setenv("COLUMNS", "400")  # argparse wraps help to the width: one line each
    rc, out, err = cli("sweep", "--help")
    assert rc == 0 and both(" ".join(out.split()), "ray")


def test_dqn_without_torch_says_both_in_one_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, "torch", None)  # import torch now raises ImportError
    rc, out, err = cli("train", "--agent", "dqn", "--episodes", "1", "--quiet")
    assert rc == 2 and err.count("\n") == 1 and err.startswith("uarm-tui: error: ") and both(err, "deep"), err
