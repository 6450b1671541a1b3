"""Import hygiene: the layers of the package, checked two ways.

* At run time, in a fresh interpreter: what importing a module actually pulls in.
* Statically, by reading every module's imports (including those inside functions):
  - only ``uarm_tui/ui`` imports textual;
  - ``uarm_tui/sim`` imports nothing from ``uarm_tui.learn`` or ``uarm_tui.ui``;
  - ``uarm_tui/learn`` uses the simulator only through the environment interface:
    from ``uarm_tui.sim`` it may import ``uarm_tui.sim.config`` (scene configs) and
    ``uarm_tui.sim.interface`` (the typed contract and the env factory) and nothing
    else, and never pymunk;
  - ``uarm_tui/robot`` (G-code for a real arm) imports nothing from the simulator,
    the learners, the replays or the dashboard, and ``serial`` only inside functions;
  - the CLI and the command modules import heavy libraries, the simulator and the
    dashboard only inside functions, so ``uarm-tui --help`` answers at once.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import uarm_tui

PACKAGE = Path(uarm_tui.__file__).resolve().parent
HEAVY = ("numpy", "gymnasium", "pymunk", "rich", "textual")
HEADLESS_COMMANDS = ("train", "greedy_test", "solve", "replay", "robot", "sweep", "compare")
LEARN_MAY_USE = ("uarm_tui.sim.config", "uarm_tui.sim.interface")


def loaded_after(code: str) -> set[str]:
    """Top-level packages and uarm_tui subpackages in sys.modules after ``code``,
    run in a fresh interpreter."""
    script = (
        f"{code}\n"
        "import json, sys\n"
        "names = set()\n"
        "for m in list(sys.modules):\n"
        "    parts = m.split('.')\n"
        "    names.add(parts[0])\n"
        "    if parts[0] == 'uarm_tui' and len(parts) > 1:\n"
        "        names.add('.'.join(parts[:2]))\n"
        "print(json.dumps(sorted(names)))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_importing_sim_loads_neither_learn_nor_ui():
    loaded = loaded_after("import uarm_tui.sim; from uarm_tui.sim import PickPlaceEnv; PickPlaceEnv().reset()")
    assert "uarm_tui.sim" in loaded  # the probe works
    assert loaded.isdisjoint({"uarm_tui.learn", "uarm_tui.ui", "textual"}), loaded


def test_importing_learn_loads_no_ui():
    code = "import pkgutil, importlib, uarm_tui.learn\n" + "".join(
        f"importlib.import_module('uarm_tui.learn.{m}')\n" for m in _modules_of("learn")
    )
    loaded = loaded_after(code)
    assert loaded.isdisjoint({"uarm_tui.ui", "textual"}), loaded


def test_the_parser_loads_nothing_heavy():
    """Building the CLI parser imports every command module, and must stay light
    so that ``uarm-tui --help`` answers at once: light modules such as
    ``uarm_tui.learn.config`` are fine; the simulator, the dashboard and the
    heavy libraries (even gymnasium and numpy) are not."""
    loaded = loaded_after("import uarm_tui.cli; uarm_tui.cli.build_parser()")
    assert "uarm_tui.commands" in loaded
    assert loaded.isdisjoint({"textual", "rich", "pymunk", "numpy", "gymnasium", "uarm_tui.ui", "uarm_tui.sim"}), loaded


@pytest.mark.parametrize(
    "code",
    [
        "import uarm_tui, gymnasium",  # the import hook registers it
        "import gymnasium, uarm_tui",  # gymnasium already loaded: registered at once
        "import uarm_tui; from gymnasium.envs.registration import registry",
    ],
)
def test_importing_the_package_registers_the_environment(code):
    script = f"{code}\nimport gymnasium\nprint(gymnasium.make(uarm_tui.ENV_ID).unwrapped.__class__.__name__)"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "PickPlaceEnv"


@pytest.mark.parametrize("name", HEADLESS_COMMANDS)
def test_headless_command_modules_load_no_textual(name):
    loaded = loaded_after(
        f"import argparse, uarm_tui.commands.{name} as c\n"
        "p = argparse.ArgumentParser(); c.register(p.add_subparsers())\n"
    )
    assert loaded.isdisjoint({"textual", "uarm_tui.ui"}), loaded


# --- static checks ---------------------------------------------------------------------
def _modules_of(sub: str) -> list[str]:
    return sorted(p.stem for p in (PACKAGE / sub).glob("*.py") if p.stem != "__init__")


def imports_of(path: Path) -> list[tuple[str, tuple[str, ...] | None, int, bool]]:
    """Every import in a file, including those inside functions, as
    ``(absolute module, names imported from it or None, line, at module level?)``."""
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    package = parts[:-1]
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    top_level: set[int] = set()
    for node in tree.body:  # imports under a module-level if/try also run at import time
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            top_level.update(id(n) for n in ast.walk(node))
    found = []
    for node in ast.walk(tree):
        top = id(node) in top_level
        if isinstance(node, ast.Import):
            found += [(alias.name, None, node.lineno, top) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.append((module, tuple(a.name for a in node.names), node.lineno, top))
    return found


def python_files(sub: str | None = None) -> list[Path]:
    root = PACKAGE if sub is None else PACKAGE / sub
    return sorted(root.rglob("*.py"))


def under(name: str, *packages: str) -> bool:
    return any(name == p or name.startswith(p + ".") for p in packages)


def targets(module: str, names: tuple[str, ...] | None) -> list[str]:
    """What an import may load: the module, and for ``from m import x`` also ``m.x``
    (x may be a submodule)."""
    return [module] if names is None else [module] + [f"{module}.{n}" for n in names]


def offending(files: list[Path], bad) -> list[str]:
    return [
        f"{p.relative_to(PACKAGE.parent)}:{line}: {module}"
        for p in files
        for module, names, line, top in imports_of(p)
        if bad(module, names, top)
    ]


def test_static_probe_sees_imports():
    """The checker itself: it must find imports this package is known to have."""
    found = {(m, n) for m, n, _, _ in imports_of(PACKAGE / "sim" / "env.py")}
    assert ("gymnasium", None) in found
    assert ("uarm_tui.sim.model", ("SceneModel", "Transition")) in found
    lazy = [top for m, _, _, top in imports_of(PACKAGE / "commands" / "solve.py") if m == "uarm_tui.learn.solver"]
    assert lazy == [False]  # inside run(): not module level


def test_only_ui_imports_textual():
    outside_ui = [p for p in python_files() if p.relative_to(PACKAGE).parts[0] != "ui"]
    assert offending(outside_ui, lambda m, n, top: under(m, "textual")) == []


def test_sim_imports_nothing_from_learn_or_ui():
    def bad(module, names, top):
        return any(under(t, "uarm_tui.learn", "uarm_tui.ui", "textual") for t in targets(module, names))

    assert offending(python_files("sim"), bad) == []


def test_learn_uses_the_simulator_only_through_the_environment():
    def bad(module, names, top):
        if under(module, "uarm_tui.ui", "textual", "pymunk"):
            return True
        if module == "uarm_tui" and names is not None:  # from uarm_tui import sim
            return any(n in ("sim", "ui") for n in names)
        if module == "uarm_tui.sim" and names is not None:  # from uarm_tui.sim import config
            return any(f"uarm_tui.sim.{n}" not in LEARN_MAY_USE for n in names)
        return under(module, "uarm_tui.sim") and not under(module, *LEARN_MAY_USE)

    assert any(m.startswith("uarm_tui.learn") for p in python_files("learn") for m, *_ in imports_of(p))
    problems = offending(python_files("learn"), bad)
    assert problems == [], (
        "uarm_tui.learn may import only uarm_tui.sim.config and uarm_tui.sim.interface from the simulator; "
        f"reach the rest through the environment (an env passed in, or interface.make_env): {problems}"
    )


def test_interface_is_light():
    """The seam everyone imports loads no physics and no numpy."""
    loaded = loaded_after("import uarm_tui.sim.interface, uarm_tui.sim.config")
    assert loaded.isdisjoint({"pymunk", "numpy", "gymnasium", "uarm_tui.learn", "uarm_tui.ui"}), loaded


def test_robot_imports_no_simulator_learner_replay_or_dashboard():
    def bad(module, names, top):
        if any(under(t, "uarm_tui.sim", "uarm_tui.learn", "uarm_tui.ui", "uarm_tui.replay", "textual") for t in targets(module, names)):
            return True
        return top and under(module, "serial")

    assert offending(python_files("robot"), bad) == []


def test_cli_and_commands_import_heavy_things_only_inside_functions():
    """At module level: no heavy library, no simulator (its package loads pymunk),
    no dashboard. What light modules pull in transitively is checked at run time
    by test_the_parser_loads_no_textual_and_nothing_heavy_but_the_registration."""
    files = [PACKAGE / "cli.py", PACKAGE / "__main__.py", *python_files("commands")]
    heavy = (*HEAVY, "uarm_tui.sim", "uarm_tui.ui")

    def bad(module, names, top):
        return top and any(under(t, *heavy) for t in targets(module, names))

    assert offending(files, bad) == []
