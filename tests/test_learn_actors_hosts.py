"""Where the actors run: Ray actors give the table local processes give; a killed
actor (a local process, a Ray actor) is started again and changes nothing; Ray
missing is one line.

Every run goes through the command line and is compared with a run on local
processes, none killed, by its saved files: the CSV byte for byte, the table's
arrays byte for byte (its manifest too, but for its creation time).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import cli
from uarm_tui.commands import train as train_command
from uarm_tui.hosting.watchdog import start_time
from uarm_tui.learn.actors.local import LocalActors

# 32 rounds of 2 x 8 (the last one actor 0's alone): actor 0 plays 32 x 8 episodes, actor 1 31 x 8
RUN = ("train", "--actors", "2", "--episodes", "504", "--seed", "3", "--no-replays", "--json")


def saved(out_dir):
    """The run's saved results: its CSV's bytes, and its table's members' bytes (the manifest without ``created``)."""
    (csv,) = out_dir.glob("*.episodes.csv")
    (table,) = out_dir.glob("*.npz")
    with np.load(table, allow_pickle=False) as npz:
        members = {k: npz[k].tobytes() for k in npz.files if k != "manifest"}
        manifest = json.loads(bytes(npz["manifest"]))
    manifest.pop("created")
    return csv.read_bytes(), members, manifest


def train(out_dir, *flags):
    """The run's actors report (``--json``: stdout holds one JSON object and nothing else)."""
    rc, out, err = cli(*RUN, "--out-dir", str(out_dir), *flags)
    assert rc == 0, err
    return json.loads(out)["actors"]


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """The run of an agent on local processes, none killed (each made once: ask before
    setting up kills)."""
    made = {}

    def reference(agent="qlearning"):
        if agent not in made:
            out = tmp_path_factory.mktemp(f"reference-{agent}")
            report = train(out, "--agent", agent)
            assert report["where"] == "local processes" and report["restarts"] == 0 and report["handouts"] == 32
            made[agent] = saved(out)
        return made[agent]

    return reference


class KillingPool:
    """A pool (local processes or Ray actors) whose actor is killed with SIGKILL around
    chosen requests: ``kills`` maps a request's number (1: the first) to ``"before"``
    (killed, and gone, before the request is sent) or ``"after"`` (killed just after:
    most likely while it plays)."""

    def __init__(self, pool, kills):
        self.pool = pool
        self.kills = kills
        self.requests = 0
        self.killed = []

    def __getattr__(self, name):
        return getattr(self.pool, name)

    def submit(self, i, request):
        self.requests += 1
        when = self.kills.get(self.requests)
        if when == "before":
            self._kill(i)
        self.pool.submit(i, request)
        if when == "after":
            self._kill(i)

    def _kill(self, i):
        pid = self.pool.pids()[i]
        born = start_time(pid)
        os.kill(pid, signal.SIGKILL)
        deadline = time.monotonic() + 30
        while start_time(pid) == born and time.monotonic() < deadline:  # gone, or a zombie: its pipes are closed
            time.sleep(0.01)
        self.killed.append(pid)


def host_killing(monkeypatch, kills):
    """``train`` hosts its actors in a :class:`KillingPool` (around what ``--ray`` would choose)."""
    kills = {int(k): v for k, v in kills.items()}
    pools = []

    def host_actors(run_, ray):
        if ray is None:
            make = LocalActors
        else:
            from uarm_tui.learn.actors.ray_actors import ray_pool

            make = ray_pool(ray)

        def factory(specs, full):
            pools.append(KillingPool(make(specs, full), kills))
            return pools[-1]

        run_.host_actors(factory)

    monkeypatch.setattr(train_command, "host_actors", host_actors)
    return pools


@pytest.mark.parametrize("agent", ["qlearning", "sarsa"])  # sarsa: an on-policy update deferred to the next step
def test_a_killed_local_actor_is_started_again_and_the_run_is_the_same(tmp_path, monkeypatch, references, agent):
    reference = references(agent)  # before the kills are set up
    pools = host_killing(monkeypatch, {9: "before", 30: "after", 31: "before"})  # actor 0 in round 5, 1 in 15, 0 in 16
    report = train(tmp_path, "--agent", agent)
    (pool,) = pools
    assert len(pool.killed) == 3 and len(set(pool.killed)) == 3  # three different processes
    assert report["restarts"] >= 2  # the "before" kills always cost a restart; the "after" one, unless it had replied
    assert report["applied"] == [256, 248]
    assert saved(tmp_path) == reference


@pytest.fixture
def ray():
    return pytest.importorskip("ray", reason="Ray is not installed (pip install 'uarm-tui[ray]'); CI installs it")


KILLING_RUNNER = """
import json, sys
import pytest
sys.path.insert(0, sys.argv[1])
import test_learn_actors_hosts as t
from uarm_tui.cli import main
pools = t.host_killing(pytest.MonkeyPatch(), json.loads(sys.argv[2]))
rc = main(sys.argv[3:])
pool = pools[0]
import ray
left = {"killed": pool.killed, "pids": pool.pids(), "restarts": pool.restarts, "ray_running": ray.is_initialized()}
sys.stderr.write("POOL " + json.dumps(left) + "\\n")
sys.exit(rc)
"""


def test_ray_actors_give_the_table_local_processes_give_even_when_killed(tmp_path, references, ray):
    """``--ray``: a new local Ray, shut down at the end; two actors killed mid-run, started
    again; the table and CSV of local processes none killed. In a process of its own,
    with its real stdout: Ray's line about the lost worker ("(raylet) A worker died
    ...") must not reach it, so that --json stays JSON."""
    import subprocess

    kills = {"9": "before", "31": "before"}  # actor 0 in round 5, actor 0 in round 16
    command = [sys.executable, "-c", KILLING_RUNNER, os.path.dirname(__file__), json.dumps(kills),
               *RUN, "--out-dir", str(tmp_path), "--ray"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout)["actors"]  # the whole of stdout: one JSON object
    pool = json.loads(done.stderr.rsplit("POOL ", 1)[1])
    assert len(set(pool["killed"])) == 2 and not set(pool["pids"]) & set(pool["killed"])
    assert report["restarts"] == pool["restarts"] == 2 and report["applied"] == [256, 248]
    assert report["where"].startswith("Ray actors (a new local Ray started for these actors, ")
    assert not pool["ray_running"]  # the Ray started for the actors was shut down
    assert saved(tmp_path) == references()


def test_ray_missing_is_one_line_naming_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    rc, out, err = cli(*RUN, "--out-dir", str(tmp_path / "o"), "--ray")
    assert rc == 2 and out == ""
    assert err == "uarm-tui: error: --ray needs Ray, which is not installed here: pip install 'uarm-tui[ray]' (in a checkout: pip install '.[ray]')\n"
    assert not (tmp_path / "o").exists()


def test_the_ray_client_missing_is_one_line_naming_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "grpc", None)  # Ray without ray[client]
    rc, out, err = cli(*RUN, "--out-dir", str(tmp_path / "o"), "--ray", "ray://127.0.0.1:10001")
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert "--ray ray://127.0.0.1:10001 needs the Ray Client, which is not installed here: pip install 'uarm-tui[ray]'" in err
    assert not (tmp_path / "o").exists()


def test_a_cluster_with_fewer_cpus_than_actors_is_refused_in_one_line(tmp_path, monkeypatch):
    from test_sweep_executors import FakeRay  # a cluster of 3 CPUs

    fake = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    rc, out, err = cli(*RUN, "--out-dir", str(tmp_path / "o"), "--ray", "auto", "--actors", "4")
    assert rc == 2 and out == "" and err.count("\n") == 1, err
    assert "--actors 4 on Ray needs 4 CPUs (one per actor); the Ray cluster at 127.0.0.1:4242 has 3" in err
    assert fake.calls == ["auto", "shutdown"]  # joined, refused, left
    assert not list((tmp_path / "o").glob("*.npz")) and not list((tmp_path / "o").glob("*.csv"))


def test_a_killed_function_learners_actor_remembers_the_pairs_it_tried(tmp_path, monkeypatch):
    """linear-q explores untried pairs first (``[learn.network] untried_first``): which
    pairs an actor tried is part of its copy, and a restarted one is told them."""
    shipped_path = Path(__file__).resolve().parent.parent / "scenes" / "wide-features.toml"
    shipped = shipped_path.read_text()
    assert "guide = 0.2" in shipped
    config = tmp_path / "unguided.toml"
    config.write_text(shipped.replace("guide = 0.2", "guide = 0"))  # actors refuse a guide
    common = ("--agent", "linear-q", "--actors", "2", "--episodes", "96", "--seed", "3", "--no-replays", "--json")
    run = ("train", "--config", str(config), *common)
    rc, out, err = cli("train", "--config", str(shipped_path), *common, "--out-dir", str(tmp_path / "guided"))
    assert rc == 2 and err.count("\n") == 1 and "guide = 0 to use actors" in err, err
    rc, out, err = cli(*run, "--out-dir", str(tmp_path / "reference"))
    assert rc == 0, err
    pools = host_killing(monkeypatch, {7: "before"})  # actor 0 in round 4 of 6
    rc, out, err = cli(*run, "--out-dir", str(tmp_path / "killed"))
    assert rc == 0, err
    assert json.loads(out)["actors"]["restarts"] == 1 and len(pools[0].killed) == 1
    assert saved(tmp_path / "killed") == saved(tmp_path / "reference")
