"""Fixtures shared by the test modules, and how the suite is spread over the cores."""

from __future__ import annotations

import signal

import pytest

from uarm_tui.learn.solver import Optimum, solve
from uarm_tui.sim.env import PickPlaceEnv

# Test files that explore the default scene's whole reachable graph (36,518 state-action
# pairs, about 7 s of physics): one worker runs them all, so `default_env` simulates each
# pair once per run rather than once per worker.
DEFAULT_GRAPH_FILES = (
    "test_learn_qstar.py", "test_learn_optimum_log.py", "test_learn_solver.py", "test_learn_planners.py", "test_learn_values.py",
)
# Test files that share one local Ray (`local_ray`, started once per process: seconds of
# start-up, and about 5 s of CPU in Ray's own processes): one worker runs them both.
RAY_FILES = ("test_learn_hogwild_ray.py", "test_sweep_executors.py")


def pytest_configure(config: pytest.Config) -> None:
    """Tests that press Ctrl-C (``signal.raise_signal``, ``os.kill``) need Python's own
    SIGINT handler, in this process and in each worker. A run started in the background
    by a non-interactive shell (``cmd &``, nohup) inherits SIGINT ignored instead."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int | None:
    """`-n auto` (pyproject.toml): no workers under `-s`, whose output only shows from
    this process; otherwise xdist's count of cores (capped by `--maxprocesses`)."""
    return 0 if config.getoption("capture") == "no" else None


# The groups that take longest (summed seconds of a whole run, heaviest first), handed out
# first (`--no-loadscope-reorder`, pyproject.toml): the longest-first order keeps a long file
# from starting last on one worker while the other has nothing left. Measured with
# `--durations=0`; a file not listed simply comes after these, in collection order.
HEAVY_FIRST = (
    "local-ray", "test_ui_training.py", "test_learn_actors.py", "test_ui_layout.py",
    "test_learn_actors_hosts.py", "test_learn_hogwild.py", "default-graph",
    "test_reliability_interrupts.py", "test_learn_actors_faults.py", "test_ui_snapshots.py", "test_ui_race.py",
    "test_learn_agents_converge.py", "test_reliability_fuzz.py", "test_learn_function_integration.py",
    "test_ui_play.py", "test_ui_startup.py", "test_sim_features.py",
)


def _group(item: pytest.Item) -> str:
    marker = item.get_closest_marker("xdist_group")
    return str(marker.args[0] if marker.args else marker.kwargs.get("name", "")) if marker else ""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Under `--dist loadgroup` a worker takes a whole group: each file is one (its module
    fixtures are built once), except the files that share the default scene's graph,
    which are one group together, and those that share a local Ray. An explicit `xdist_group` mark wins. The heaviest groups
    come first (HEAVY_FIRST); the order within each stays as collected."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            name = item.path.name
            name = "default-graph" if name in DEFAULT_GRAPH_FILES else "local-ray" if name in RAY_FILES else name
            item.add_marker(pytest.mark.xdist_group(name))
    rank = {name: i for i, name in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(_group(item), len(HEAVY_FIRST)))  # stable: files keep their order


@pytest.fixture(scope="session", autouse=True)
def one_preload_for_every_fork_server():
    """A process has one fork server: the first kind of worker it forks (sweep workers, tabular
    actors, a network's actors) sets what it preloads, and every later kind forks from it
    without its own modules; a network's actors then import torch each (2.5 s of CPU apiece).
    In the suite, whichever test starts a worker's fork server, it preloads every kind's modules
    (uarm_tui.hosting.processes.worker_context: a name it cannot import is skipped)."""
    from multiprocessing import forkserver

    real = forkserver.set_forkserver_preload

    def every_kind(names: list[str]) -> None:
        from uarm_tui.learn.actors.hogwild import PRELOAD
        from uarm_tui.learn.actors.local import ACTOR_PRELOAD
        from uarm_tui.learn.function_values import TORCH_PRELOAD_MODULES
        from uarm_tui.sweep.executors import FORKSERVER_PRELOAD

        union = [*names, *FORKSERVER_PRELOAD, *ACTOR_PRELOAD, *PRELOAD, *TORCH_PRELOAD_MODULES]
        real(list(dict.fromkeys(union)))  # the caller's first: the lifeline leads

    forkserver.set_forkserver_preload = every_kind
    yield
    forkserver.set_forkserver_preload = real


@pytest.fixture(autouse=True)
def no_columns(monkeypatch):
    """Headless output folds to COLUMNS when it is set (uarm_tui/width.py): the suite reads
    unfolded lines, whatever the shell that runs it exports. A test that wants a width sets it.
    Set first, then deleted: readline (imported with pdb) may have put COLUMNS into the process's
    C environment, which os.environ does not show but subprocesses inherit."""
    monkeypatch.setenv("COLUMNS", "0")
    monkeypatch.delenv("COLUMNS")


@pytest.fixture
def work(tmp_path, monkeypatch):
    """An empty working directory (the current one for the test) with an ``out/`` directory."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    return tmp_path


@pytest.fixture(scope="session")
def default_env() -> PickPlaceEnv:
    """The default scene, shared by the tests that read its whole reachable graph through
    the planning interface (``transition``, ``start_obs``): its exact transition cache
    then simulates each pair once per test process. A test that steps it resets it first."""
    return PickPlaceEnv()


@pytest.fixture(scope="session")
def default_optimum(default_env) -> Optimum:
    """The exact optimum of the default scene (solved once per test session)."""
    return solve(default_env)


@pytest.fixture(scope="session")
def local_ray():
    """One local Ray of 2 CPUs for the Ray tests of this process (RAY_FILES), which ``--ray``
    uses as it finds it; left running to the session's end (started once: it takes seconds)."""
    import logging

    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'uarm-tui[ray]'); CI installs it")
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, logging_level=logging.ERROR, log_to_driver=False)
    yield ray
    if started:
        ray.shutdown()


@pytest.fixture(scope="module")
def shared_models():
    """Opt-in (``pytestmark = pytest.mark.usefixtures("shared_models")``): every environment
    ``sim.factory.make_env`` builds in this module's process (in-process ``train`` runs, their
    Q* measures) steps one model per scene, as the dashboard's and the sweeps' environments
    do (``PickPlaceEnv(model=...)``), so each state-action pair is simulated once for the
    module rather than once a run. Only for tests about files, output and learners, never
    physics counts: a model's outcomes are the same whether it is shared or not."""
    from uarm_tui.sim import factory
    from uarm_tui.sim.config import SceneConfig
    from uarm_tui.sim.env import PickPlaceEnv

    models: dict[str, object] = {}
    fresh_env = factory.make_env

    def make_env(scene: SceneConfig | None = None):
        scene = scene or SceneConfig()
        model = models.get(scene.digest())
        if model is None:
            model = models[scene.digest()] = fresh_env(scene).model
        return PickPlaceEnv(model=model)

    patch = pytest.MonkeyPatch()
    patch.setattr(factory, "make_env", make_env)
    yield models
    patch.undo()

