"""Import hygiene: the layers of the package, checked two ways.

* At run time, in a fresh interpreter: what importing a module actually pulls in.
* Statically, by reading every module's imports (including those inside functions
  and those only for type checkers):
  - no import circle anywhere in ``uarm_tui``, and ``uarm_tui/sim/interface.py``
    (the bottom floor of the simulator) imports nothing of the project;
  - only ``uarm_tui/ui`` imports textual;
  - ``uarm_tui/sim`` imports nothing from ``uarm_tui.learn`` or ``uarm_tui.ui``;
  - ``uarm_tui/learn``, ``uarm_tui/replay`` and ``uarm_tui/ui`` use the simulator
    only through its contract: from ``uarm_tui.sim`` they may import
    ``uarm_tui.sim.interface`` (the words and protocols), ``uarm_tui.sim.config``
    (scene settings) and ``uarm_tui.sim.factory`` (what builds the simulator) and
    nothing else; ``learn`` never pymunk;
  - the packages stand on floors (:data:`FLOORS`, docs/architecture.md): every import
    between two of them goes down, none up and none sideways;
  - ``uarm_tui/hosting`` (starting processes, lifelines, the watchdog, the Ray
    connection) imports nothing of the project but itself, ``errors`` and ``numbers``;
    ``uarm_tui/learn`` imports nothing from ``sweep``, ``ui`` or ``commands``;
  - every fork server preload list names modules that exist, the lifeline first;
  - ``uarm_tui/robot`` (G-code for a real arm) imports nothing from the simulator,
    the learners, the replays or the dashboard, and ``serial`` only inside functions;
  - the CLI and the command modules import heavy libraries, the simulator and the
    dashboard only inside functions, so ``uarm-tui --help`` answers at once.
"""

from __future__ import annotations

import ast
import functools
import json
import subprocess
import sys
from pathlib import Path

import pytest

import uarm_tui

PACKAGE = Path(uarm_tui.__file__).resolve().parent
HEAVY = ("numpy", "gymnasium", "pymunk", "rich", "textual")
HEADLESS_COMMANDS = ("train", "greedy_test", "solve", "replay", "robot", "sweep", "compare")
CONTRACT = ("uarm_tui.sim.config", "uarm_tui.sim.interface", "uarm_tui.sim.factory")  # what learn, replay, ui may import of sim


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
    assert "uarm_tui.learn" in loaded  # the probe works
    assert loaded.isdisjoint({"uarm_tui.ui", "textual", "uarm_tui.sweep", "uarm_tui.commands"}), loaded


def test_importing_hosting_loads_nothing_of_the_project_above_it():
    """Every module but the fork server's preload module (importing it ties this
    interpreter's life to its parent's, which is all it is for)."""
    names = [m for m in _modules_of("hosting") if m != "forkserver_lifeline"]
    loaded = loaded_after("".join(f"import uarm_tui.hosting.{m}\n" for m in names))
    assert "uarm_tui.hosting" in loaded  # the probe works
    project = {n for n in loaded if n.startswith("uarm_tui.")}
    assert project <= {"uarm_tui.hosting", "uarm_tui.errors", "uarm_tui.numbers"}, project
    assert loaded.isdisjoint({"ray", "numpy", "torch"}), loaded  # Ray is imported only when it is asked for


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


@functools.lru_cache(maxsize=None)
def imports_of(path: Path) -> tuple[tuple[str, tuple[str, ...] | None, int, bool], ...]:
    """Every import in a file, including those inside functions, as
    ``(absolute module, names imported from it or None, line, at module level?)``.
    Parsed once per file for the module's checks (the package does not change under them)."""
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
    return tuple(found)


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


def reaches_past_the_contract(module: str, names: tuple[str, ...] | None) -> bool:
    """Does this import reach a simulator module other than the contract?"""
    if module == "uarm_tui" and names is not None:  # from uarm_tui import sim
        return "sim" in names
    if module == "uarm_tui.sim":  # the package's lazy names (PickPlaceEnv, ...) or a submodule
        return names is None or any(f"uarm_tui.sim.{n}" not in CONTRACT for n in names)
    return under(module, "uarm_tui.sim") and not under(module, *CONTRACT)


@pytest.mark.parametrize("layer", ["learn", "replay", "ui"])
def test_the_layers_above_use_the_simulator_only_through_its_contract(layer):
    def bad(module, names, top):
        if layer == "learn" and under(module, "uarm_tui.ui", "textual", "pymunk"):
            return True
        return reaches_past_the_contract(module, names)

    assert any(under(m, f"uarm_tui.{layer}") for p in python_files(layer) for m, *_ in imports_of(p))
    problems = offending(python_files(layer), bad)
    assert problems == [], (
        f"uarm_tui.{layer} may import from the simulator only {', '.join(CONTRACT)}; "
        f"reach the rest through the factory (or an env passed in): {problems}"
    )


def test_the_contract_rule_catches_an_import_of_a_simulator_internal():
    """The rule above can fail: each of these imports is refused, the contract's are not."""
    refused = [
        ("uarm_tui.sim.model", ("SceneModel",)),
        ("uarm_tui.sim.env", None),
        ("uarm_tui.sim", ("PickPlaceEnv",)),
        ("uarm_tui.sim", ("lattice",)),
        ("uarm_tui", ("sim",)),
        ("uarm_tui.sim.physics", ("MAX_PATH_POINTS",)),
    ]
    allowed = [("uarm_tui.sim.interface", ("Place",)), ("uarm_tui.sim.factory", ("make_env",)), ("uarm_tui.sim", ("config",))]
    assert all(reaches_past_the_contract(m, n) for m, n in refused)
    assert not any(reaches_past_the_contract(m, n) for m, n in allowed)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports (``from m import x`` counts
    ``m.x`` when that is a module), every import included: inside functions, and
    under ``if TYPE_CHECKING``."""
    modules = {module_name(p): p for p in python_files()}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        graph[name] = {
            t for module, names, _, _ in imports_of(path) for t in targets(module, names) if t in modules and t != name
        }
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle_anywhere_in_the_package():
    graph = import_graph()
    assert "uarm_tui.sim.factory" in graph["uarm_tui.learn.run"]  # the probe sees imports
    assert cycles(graph) == []


# The floors of the package, lowest first: a package or top-level module may import
# only from floors below its own (and from itself). Two on one floor know nothing of
# each other. docs/architecture.md draws the same picture.
FLOORS = (
    ("uarm_tui", "errors", "faults", "numbers", "paths", "width"),  # "uarm_tui": the package's __init__ (__version__)
    ("atomic", "bounded_read", "progress", "hosting"),
    ("settings", "locks"),
    ("sim", "robot"),
    ("learn",),
    ("replay", "sweep"),
    ("ui",),
    ("commands",),
    ("cli",),
    ("__main__",),
)


def package_of(module: str) -> str:
    """``uarm_tui.learn.actors.local`` -> ``learn``; ``uarm_tui`` -> ``uarm_tui``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def upward_arrows(graph: dict[str, set[str]]) -> list[str]:
    """Imports from one package to another that do not go to a lower floor (or touch
    a package with no floor)."""
    floor = {name: i for i, names in enumerate(FLOORS) for name in names}

    def up(a: str, b: str) -> bool:
        fa, fb = floor.get(package_of(a)), floor.get(package_of(b))
        return fa is None or fb is None or fb >= fa

    return sorted(f"{a} -> {b}" for a, deps in graph.items() for b in deps if package_of(a) != package_of(b) and up(a, b))


def test_every_package_has_a_floor():
    tops = {package_of(m) for m in import_graph()}
    floors = {name for names in FLOORS for name in names}
    assert tops == floors, (
        f"without a floor: {sorted(tops - floors)}; gone: {sorted(floors - tops)}: "
        "FLOORS here and the floors paragraph of docs/architecture.md name every package and top-level module"
    )


def test_the_floor_rule_catches_an_arrow_up_or_sideways():
    graph = {
        "uarm_tui.learn.actors.local": {"uarm_tui.sweep.lifeline", "uarm_tui.hosting.lifeline"},
        "uarm_tui.sweep.executors": {"uarm_tui.replay.format", "uarm_tui.learn.run", "uarm_tui.sweep.plan"},
        "uarm_tui.hosting.processes": {"uarm_tui.errors"},
    }
    assert upward_arrows(graph) == ["uarm_tui.learn.actors.local -> uarm_tui.sweep.lifeline",
                                    "uarm_tui.sweep.executors -> uarm_tui.replay.format"]


def test_no_import_goes_up_a_floor_or_sideways():
    graph = import_graph()
    assert "uarm_tui.hosting.processes" in graph["uarm_tui.sweep.executors"]  # the probe sees imports
    assert upward_arrows(graph) == []


def test_the_architecture_map_lists_the_floors_as_the_test_does():
    """docs/architecture.md's "Floors of the package" paragraph: the same floors, in order."""
    import re

    text = (PACKAGE.parent / "docs" / "architecture.md").read_text(encoding="utf-8")
    paragraph = text.split("**Floors of the package.**", 1)[1].split("\n\n", 1)[0]
    listed = " ".join(paragraph.split("(lowest first):", 1)[1].split("(`FLOORS`", 1)[0].split())
    documented = tuple(
        tuple("uarm_tui" if n == "__init__" else n for n in re.findall(r"`(\w+)`", floor)) for floor in listed.split(" · ")
    )
    assert documented == FLOORS


def test_learn_imports_nothing_from_sweep_ui_or_commands():
    """A run's actors start their processes through ``hosting``, not through a sweep's machinery."""
    def bad(module, names, top):
        return any(under(t, "uarm_tui.sweep", "uarm_tui.ui", "uarm_tui.commands", "textual") for t in targets(module, names))

    assert offending(python_files("learn"), bad) == []


def test_hosting_imports_nothing_of_the_project_but_itself_errors_and_numbers():
    allowed = ("uarm_tui.hosting", "uarm_tui.errors", "uarm_tui.numbers")

    def bad(module, names, top):
        if module == "uarm_tui":  # from uarm_tui import x
            return names is None or any(f"uarm_tui.{n}" not in allowed for n in names)
        return under(module, "uarm_tui") and not under(module, *allowed)

    found = [m for p in python_files("hosting") for m, *_ in imports_of(p)]
    assert "uarm_tui.hosting.lifeline" in found  # the probe sees imports
    assert offending(python_files("hosting"), bad) == []


def preload_lists() -> dict[str, list[str]]:
    """Every module-level ``...PRELOAD`` list of the package (fork server preloads), by where it is."""
    import importlib

    found = {}
    for path in python_files():
        if "PRELOAD = " not in path.read_text(encoding="utf-8"):
            continue
        module = importlib.import_module(module_name(path))
        for name, value in vars(module).items():
            if name.endswith("PRELOAD") and isinstance(value, list):
                found[f"{module.__name__}.{name}"] = value
    return found


def test_every_preload_list_names_modules_that_exist_the_lifeline_first():
    """A fork server skips a preload module it cannot import without a word, so a
    stale name (a module moved) would leave it, and every worker, alive after a
    SIGKILL of its parent: each list names importable modules, the lifeline first."""
    import importlib.util

    from uarm_tui.hosting.processes import LIFELINE

    lists = preload_lists()
    assert {"uarm_tui.sweep.executors.FORKSERVER_PRELOAD", "uarm_tui.learn.actors.local.ACTOR_PRELOAD",
            "uarm_tui.learn.actors.hogwild.PRELOAD"} <= set(lists)
    assert importlib.util.find_spec(LIFELINE) is not None
    missing = {where: [m for m in names if importlib.util.find_spec(m) is None] for where, names in lists.items()}
    assert {where: m for where, m in missing.items() if m} == {}
    assert {where: names[0] for where, names in lists.items() if names[0] != LIFELINE} == {}


def test_the_interface_imports_nothing_of_the_project():
    found = [m for m, *_ in imports_of(PACKAGE / "sim" / "interface.py") if under(m, "uarm_tui")]
    assert found == []


def test_no_module_of_the_package_is_named_like_a_test_file():
    assert [p for p in python_files() if p.name.startswith("test_")] == []


def test_loading_a_replay_loads_no_physics():
    """Reading and checking a replay needs the format limits and the lattice, not Pymunk."""
    shipped = PACKAGE.parent / "replays" / "default-test.jsonl"
    loaded = loaded_after(f"import uarm_tui.replay.format as f; f.load_replay({str(shipped)!r})")
    assert "uarm_tui.replay" in loaded  # the probe works
    assert "pymunk" not in loaded, loaded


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


def test_the_architecture_map_shows_the_simulator_floors_as_they_are():
    """docs/architecture.md's table of sim's floors: a module's floor is one above
    the highest simulator module it imports."""
    import re

    graph = import_graph()
    sim = {m: {d for d in deps if d.startswith("uarm_tui.sim.")} for m, deps in graph.items() if m.startswith("uarm_tui.sim.")}
    floor: dict[str, int] = {}

    def floor_of(m: str) -> int:
        if m not in floor:
            floor[m] = 1 + max((floor_of(d) for d in sim[m]), default=-1)
        return floor[m]

    documented = {}
    text = (PACKAGE.parent / "docs" / "architecture.md").read_text(encoding="utf-8")
    for number, cell in re.findall(r"^\| (\d+) \| ([^|]+) \|", text, flags=re.M):
        for name in re.findall(r"`(\w+)\.py`", cell):
            documented[f"uarm_tui.sim.{name}"] = int(number)
    assert documented == {m: floor_of(m) for m in sim}
