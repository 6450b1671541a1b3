"""Executors: the same rows in this process, on a process pool and on Ray; lost
workers retried; Ctrl-C with work in flight; Ray missing."""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time

import pytest

import sweep_fakes
from cli_helpers import cli
from uarm_tui.errors import UarmError
from uarm_tui.sweep.engine import SweepLatch, run_sweep
from uarm_tui.sweep.executors import PoolExecutor, RayExecutor
from uarm_tui.sweep.plan import expand, with_outputs
from uarm_tui.sweep.results import ResultsFile, load_rows

TINY_SWEEP = """
[sweep]
agents = ["qlearning", "random"]
seeds = "0-1"
[learn]
epsilon = [0.3, 0.6]
max_episodes = 40
min_episodes = 10
"""


class Flag:
    pressed = False


@pytest.fixture(scope="session")
def ray_session(local_ray):
    """One local Ray for the whole session (conftest's): its start-up is the expensive part."""
    local_ray.cloudpickle.register_pickle_by_value(sweep_fakes)  # Ray workers do not have tests/ on their path
    return local_ray


def rows_without_wall_time(path):
    rows = load_rows(path)
    return sorted(({k: v for k, v in r.items() if k != "wall_time"} for r in rows), key=lambda r: r["key"])


def test_the_same_sweep_gives_the_same_rows_serial_pool_and_ray(tmp_path, ray_session):
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(TINY_SWEEP)
    results = {}
    for name, flags in {"serial": ["--workers", "1"], "pool": ["--workers", "2"], "ray": ["--ray"]}.items():
        rc, out, err = cli("sweep", str(sweep), "--out", str(tmp_path / name), *flags, "--json")
        assert rc == 0, err
        summary = json.loads(out)
        assert summary["done"] == 8 and summary["failed"] == 0, summary
        results[name] = rows_without_wall_time(tmp_path / name / "results.csv")
    assert len(results["serial"]) == 8
    assert {r["agent"] for r in results["serial"]} == {"qlearning", "random"}
    assert results["pool"] == results["serial"]
    assert results["ray"] == results["serial"]


def test_a_lost_ray_worker_is_retried(tmp_path, ray_session):
    runs = with_outputs(expand({"sweep": {"seeds": "0-3"}}).runs, tmp_path)
    path = tmp_path / "r.csv"
    result = run_sweep(runs, ResultsFile(path), RayExecutor(None, task=sweep_fakes.crash_once_task), Flag())
    assert (result.done, result.failed) == (4, 0)
    assert os.path.exists(f"{runs[1].save_to}.crashed")  # it did die once
    assert sorted(r["key"] for r in load_rows(path)) == sorted(r.key for r in runs)


def test_a_lost_pool_worker_is_retried(tmp_path):
    runs = with_outputs(expand({"sweep": {"seeds": "0-3"}}).runs, tmp_path)
    path = tmp_path / "r.csv"
    result = run_sweep(runs, ResultsFile(path), PoolExecutor(2, task=sweep_fakes.crash_once_task), Flag())
    assert (result.done, result.failed) == (4, 0)
    assert os.path.exists(f"{runs[1].save_to}.crashed")
    rows = {r["key"]: r for r in load_rows(path)}
    assert sorted(rows) == sorted(r.key for r in runs) and {r["status"] for r in rows.values()} == {"ok"}


def test_a_worker_that_always_dies_is_recorded_as_an_error(tmp_path):
    runs = with_outputs(expand({"sweep": {"seeds": "0-2"}}).runs, tmp_path)
    path = tmp_path / "r.csv"
    executor = PoolExecutor(2, task=sweep_fakes.crash_always_task, max_retries=1)
    result = run_sweep(runs, ResultsFile(path), executor, Flag())
    rows = {r["seed"]: r for r in load_rows(path)}
    assert result.done == 3 and rows[1]["status"] == "error" and "worker process lost 2 times running it alone" in rows[1]["error"]
    assert rows[0]["status"] == rows[2]["status"] == "ok"  # lost with the pool, retried, fine


def test_workers_that_always_die_stop_the_sweep_in_one_line(tmp_path):
    runs = with_outputs(expand({"sweep": {"seeds": "0-5"}}).runs, tmp_path)
    path = tmp_path / "r.csv"
    with pytest.raises(UarmError, match="worker processes die before finishing any run"):
        run_sweep(runs, ResultsFile(path), PoolExecutor(2, task=sweep_fakes.crash_every_task, max_retries=1), Flag())
    rows = load_rows(path)  # the runs that used up their retries before the pattern showed
    assert len(rows) < len(runs) and all(r["status"] == "error" and "worker process lost" in r["error"] for r in rows)


def test_ctrl_c_with_a_pool_waits_for_running_runs_and_keeps_their_rows(tmp_path):
    runs = with_outputs(expand({"sweep": {"seeds": "0-39"}}).runs, tmp_path)
    path = tmp_path / "r.csv"
    marker = f"{runs[2].save_to}.running"

    def press_ctrl_c_when_seed_2_runs():
        deadline = time.monotonic() + 30
        while not os.path.exists(marker) and time.monotonic() < deadline:
            time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)

    presser = threading.Thread(target=press_ctrl_c_when_seed_2_runs)
    presser.start()
    with SweepLatch(quiet=True) as stop:
        result = run_sweep(runs, ResultsFile(path), PoolExecutor(2, task=sweep_fakes.slow_task), stop)
    presser.join()
    rows = load_rows(path)
    keys = [r["key"] for r in rows]
    assert result.interrupted and runs[2].key in keys  # the run that was executing was awaited
    assert 3 <= len(rows) < len(runs) and result.remaining == len(runs) - len(rows)
    assert all(r["status"] == "ok" for r in rows) and path.read_bytes().endswith(b"\n")


def test_ray_missing_is_one_line_saying_how_to_install_it(tmp_path, monkeypatch):
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(TINY_SWEEP)
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    rc, out, err = cli("sweep", str(sweep), "--ray", "--out", str(tmp_path / "o"))
    assert rc == 2 and out == ""
    assert err == "uarm-tui: error: --ray needs Ray, which is not installed here: pip install 'uarm-tui[ray]' (in a checkout: pip install '.[ray]')\n"
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("where", ["pool", "ray"])
def test_after_the_first_ctrl_c_no_queued_run_starts(tmp_path, where, request):
    executor = PoolExecutor(2, task=sweep_fakes.marked_task)
    if where == "ray":
        request.getfixturevalue("ray_session")  # 2 CPUs
        executor = RayExecutor(None, task=sweep_fakes.marked_task)
    runs = with_outputs(expand({"sweep": {"seeds": "0-19"}}).runs, tmp_path)
    path = tmp_path / "r.csv"
    seen = {}

    def starts():  # run key -> when it started
        found = {}
        for marker in tmp_path.glob("*.started"):
            text = marker.read_text()
            if text:
                found[marker.name.split("-")[-1].split(".")[0]] = float(text)
        return found

    def recorded():
        lines = path.read_bytes().split(b"\n")[1:-1] if path.exists() else []
        return {line.split(b",")[0].decode() for line in lines}

    def press_while_two_run():
        # press when every run handed out has started (two running, the rest recorded: none is on
        # its way to a worker) and both running ones started lately, so that a run held in a
        # queue could start only a good while after the press, when one of them ends
        period = sweep_fakes.MARKED_SECONDS
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            before = recorded()
            running = {k: t for k, t in starts().items() if k not in before}
            if len(running) == 2 and recorded() == before and time.monotonic() - min(running.values()) < 0.55 * period:
                break
            time.sleep(0.005)
        seen["press"] = time.monotonic()
        os.kill(os.getpid(), signal.SIGINT)

    presser = threading.Thread(target=press_while_two_run)
    presser.start()
    with SweepLatch(quiet=True) as stop:
        result = run_sweep(runs, ResultsFile(path), executor, stop)
    presser.join()
    assert result.interrupted
    late = {k: round(t - seen["press"], 3) for k, t in starts().items() if t > seen["press"] + 0.2}
    assert late == {}  # no run started after the Ctrl-C (a queued one would start 0.9 s or more after it)
    assert recorded() == set(starts())  # and every run that started was awaited and recorded


def _processes():
    """pid -> (parent pid, state), from ps (not from the code under test)."""
    import subprocess

    table = {}
    for line in subprocess.run(["ps", "-eo", "pid=,ppid=,stat="], capture_output=True, text=True, check=True).stdout.splitlines():
        pid, ppid, state = line.split()[:3]
        table[int(pid)] = (int(ppid), state)
    return table


def _descendants(pid):
    table = _processes()
    found, todo = [], [pid]
    while todo:
        parent = todo.pop()
        for child, (ppid, _) in table.items():
            if ppid == parent:
                found.append(child)
                todo.append(child)
    return found


def _survivors(pids):
    table = _processes()
    return [p for p in pids if p in table and not table[p][1].startswith("Z")]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG and the watchdog are Linux's")
@pytest.mark.parametrize("executor", [("--workers", "2"), ("--ray",)], ids=["pool", "local-ray"])
def test_workers_die_with_a_killed_sweep(tmp_path, executor):
    import subprocess

    if executor == ("--ray",):
        pytest.importorskip("ray")
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nseeds = "0-3"\n[learn]\nmax_episodes = 50\nmin_episodes = 10\n')
    marker = tmp_path / "paused"
    env = {**os.environ, "UARM_TUI_PAUSE_AT_EPISODE": "1", "UARM_TUI_PAUSE_SECONDS": "120",
           "UARM_TUI_PAUSE_MARKER": str(marker)}
    proc = subprocess.Popen([sys.executable, "-m", "uarm_tui", "sweep", str(sweep), *executor,
                             "--out", str(tmp_path / "out"), "--quiet"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not marker.exists() and time.monotonic() < deadline:  # a worker sits in its run
            time.sleep(0.05)
        assert marker.exists()
        time.sleep(1)  # the watchdog's snapshot includes everything started so far
        family = _descendants(proc.pid)
        assert len(family) >= 3  # the fork server and its workers, or Ray's processes
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 15
    while _survivors(family) and time.monotonic() < deadline:
        time.sleep(0.2)
    survivors = _survivors(family)
    for p in survivors:  # leave nothing behind, even when the test fails
        os.kill(p, signal.SIGKILL)
    assert survivors == []


class FakeRay:
    """Stands in for the ray module: records how it was asked to start."""

    def __init__(self, fail=None):
        self.calls = []
        self.fail = fail

    def is_initialized(self):
        return False

    def init(self, address=None, **kwargs):
        self.calls.append(address)
        if self.fail:
            raise ConnectionError(self.fail)

        class Context:
            address_info = {"gcs_address": "127.0.0.1:4242"}

        return Context()

    def cluster_resources(self):
        return {"CPU": 3.0}

    def shutdown(self):
        self.calls.append("shutdown")


def test_plain_ray_starts_a_local_ray_and_says_which_ray_it_used(tmp_path, monkeypatch):
    fake = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    executor = RayExecutor(None)
    executor.connect()
    assert fake.calls == ["local"]  # never a running `ray start` cluster
    assert executor.cluster == "a new local Ray started for this sweep, 3 CPUs"
    executor.close()
    joined = RayExecutor("auto")
    joined.connect()
    assert fake.calls[-1] == "auto" and joined.cluster == "the Ray cluster at 127.0.0.1:4242, 3 CPUs"


def test_ray_auto_without_a_cluster_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", FakeRay(fail="Could not find any running Ray instance."))
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(TINY_SWEEP)
    rc, out, err = cli("sweep", str(sweep), "--ray", "auto", "--out", str(tmp_path / "o"))
    assert rc == 2 and out == "" and err.count("\n") == 1 and "Could not find any running Ray" in err
    assert not (tmp_path / "o").exists()  # no header-only results.csv


def test_ray_client_missing_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "grpc", None)  # Ray without ray[client]
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(TINY_SWEEP)
    rc, out, err = cli("sweep", str(sweep), "--ray", "ray://127.0.0.1:10001", "--out", str(tmp_path / "o"))
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert "needs the Ray Client, which is not installed here: pip install 'uarm-tui[ray]'" in err
    assert not (tmp_path / "o").exists()


def test_json_stdout_holds_only_json_when_something_writes_to_fd_1(tmp_path, monkeypatch, capfd):
    from uarm_tui.cli import main
    from uarm_tui.commands import sweep as sweep_command
    from uarm_tui.sweep.executors import SerialExecutor

    monkeypatch.setattr(sweep_command, "make_executor", lambda args, todo, actors=1: SerialExecutor(sweep_fakes.noisy_task))
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(TINY_SWEEP)
    rc = main(["sweep", str(sweep), "--out", str(tmp_path / "o"), "--json"])
    out, err = capfd.readouterr()
    assert rc == 0
    assert json.loads(out)["done"] == 8  # one JSON object, nothing else
    assert "(raylet) A worker died" in err  # the noise went to stderr
