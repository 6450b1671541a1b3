"""The declared learner seam (learn/learner.py) and the registry (learn/agents/__init__.py):
what the loop, the actors and the readers use is declared, never probed."""

from __future__ import annotations

import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

from uarm_tui.errors import UarmError
from uarm_tui.learn.actors.actor import check_actors
from uarm_tui.learn.agents import LEARNERS, make_agent, storage_kinds
from uarm_tui.learn.config import HOGWILD, LearnConfig
from uarm_tui.learn.learner import Learner, LearnerBase
from uarm_tui.learn.network_config import NetworkConfig
from uarm_tui.learn.storage import make_manifest, save_table
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import make_env

PACKAGE = Path(__file__).resolve().parent.parent / "uarm_tui"
SEAM_USERS = ("learn/actors", "commands", "ui")  # what drives or reads a learner without being one


def _sources(*folders: str) -> list[tuple[Path, str]]:
    return [(p, p.read_text()) for f in folders for p in sorted((PACKAGE / f).rglob("*.py"))]


def test_nothing_that_drives_a_learner_probes_it_or_tests_its_name():
    names = "|".join(re.escape(n) for n in LEARNERS)
    probes = {
        "isinstance on a values class": re.compile(r"isinstance\([^)]*(QTable|NetworkValues|LinearValues)"),
        "a learner-name test": re.compile(rf"""[!=]= ?["']({names})["']"""),
        "getattr on a learner, its values or an env": re.compile(r"getattr\(\s*[\w.]*(agent|learner|values|env)\b"),
        "a method compared with its base class's": re.compile(r"\.acted is (not )?"),
    }
    found = [
        f"{p.relative_to(PACKAGE)}:{n}: {what}"
        for p, text in _sources(*SEAM_USERS)
        for n, line in enumerate(text.splitlines(), 1)
        for what, rx in probes.items()
        if rx.search(line)
    ]
    assert not found, found


def test_the_actors_need_no_type_ignores_for_the_learner_or_the_env():
    found = [
        f"{p.relative_to(PACKAGE)}:{n}"
        for p, text in _sources("learn/actors")
        for n, line in enumerate(text.splitlines(), 1)
        if "type: ignore[attr-defined]" in line or "getattr(" in line
    ]
    assert not found, found


def _learner(name: str):
    features = LEARNERS[name].features
    env = make_env(SceneConfig(observation="features" if features else "absolute"))
    return make_agent(name, None, LearnConfig(network=NetworkConfig(hidden_units=8)), env, 0)


def _members(protocol: type) -> set[str]:
    own = {k for k in vars(protocol) if not k.startswith("_")}
    return own | set(getattr(protocol, "__annotations__", {}))


@pytest.mark.parametrize("name", list(LEARNERS))
def test_every_registered_learner_has_every_member_of_the_seam(name):
    learner = _learner(name)
    missing = sorted(m for m in _members(Learner) if not hasattr(learner, m))
    assert not missing, f"{name} lacks {missing}"
    values_missing = [m for m in ("published", "receive", "publishes_changes", "action_values", "kind") if not hasattr(learner.values, m)]
    assert not values_missing, f"{name}'s values lack {values_missing}"


@pytest.mark.parametrize("name", list(LEARNERS))
def test_the_declared_capabilities_say_what_the_code_does(name):
    cls = LEARNERS[name].cls
    overrides_acted = inspect.getattr_static(cls, "acted") is not inspect.getattr_static(LearnerBase, "acted")
    assert cls.settles_when_acted == overrides_acted
    learner = _learner(name)
    assert learner.marks_tried == (LEARNERS[name].features and learner.config.network.untried_first)
    # a learner whose table is everything publishes its rows, as a table does
    assert not learner.table_is_everything or learner.values.publishes_changes


@pytest.mark.parametrize("name", list(LEARNERS))
def test_hogwild_is_refused_exactly_where_the_registry_says(name):
    learn = LearnConfig(actor_mode=HOGWILD, actors=2, exploration_bonus=0.0)
    if LEARNERS[name].hogwild is None:
        with pytest.raises(UarmError, match="hogwild"):
            check_actors(name, learn)
    else:
        check_actors(name, learn)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_every_registered_learner_names_the_storage_kind_of_its_values(name):
    storage = LEARNERS[name].storage
    assert storage.name == _learner(name).values.kind
    assert storage_kinds()[storage.name] is storage


def test_a_table_of_every_storage_kind_loads_in_a_process_that_imports_storage_alone(tmp_path):
    """Registration is the registry's explicit table, not a side effect of what else was imported."""
    progress = {"episodes": 0, "successes": 0, "steps": 0, "first_success": None, "first_optimal": None}
    saved = {}
    for name, entry in LEARNERS.items():
        if entry.storage.name in saved:
            continue
        learner = _learner(name)
        scene = SceneConfig(observation="features" if entry.features else "absolute")
        learn = LearnConfig(network=NetworkConfig(hidden_units=8))
        path = tmp_path / f"{name}.npz"
        save_table(path, learner.values, make_manifest(scene, learn, 0, name, progress, None))
        saved[entry.storage.name] = path
    script = (
        "import sys\nfrom uarm_tui.learn.storage import load_table\n"
        "for p in sys.argv[1:]:\n    print(load_table(p).values.kind)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script, *map(str, saved.values())], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == list(saved)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_every_registry_line_names_its_class_by_the_class_s_own_name(name):
    assert LEARNERS[name].name == name == LEARNERS[name].cls.name


def test_the_registry_reads_the_names_without_loading_any_learner():
    """The CLI's parser and the settings ask for names: that must not import numpy or a learner."""
    script = (
        "import sys\nfrom uarm_tui.learn.agents import learner_names, learners_for, default_learner\n"
        "learner_names(), learners_for(True), default_learner(False)\n"
        "print(sorted(m for m in sys.modules if m == 'numpy' or m.startswith('uarm_tui.learn.agents.')))"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
