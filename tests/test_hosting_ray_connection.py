"""The one Ray connection of sweeps and actors (``uarm_tui.hosting.ray_connection``),
on a stand-in for the ray module: what a local Ray of our own is started with, its
watchdog, and a Ray session someone else started left running."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from test_sweep_executors import FakeRay
from uarm_tui.hosting.ray_connection import RayConnection
from uarm_tui.hosting.watchdog import start_time


class RecordingRay(FakeRay):
    def __init__(self, running=False):
        super().__init__()
        self.running = running
        self.kwargs = {}

    def is_initialized(self):
        return self.running

    def init(self, address=None, **kwargs):
        self.kwargs = kwargs
        return super().init(address, **kwargs)


def test_a_local_ray_of_our_own_gets_its_cpus_a_watchdog_and_is_shut_down(monkeypatch):
    fake = RecordingRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    connection = RayConnection(None, num_cpus=5, purpose="these actors")
    assert connection.connect()[1] is True
    assert connection.connect()[1] is True and fake.calls == ["local"]  # connected once
    assert fake.kwargs["num_cpus"] == 5 and fake.kwargs["include_dashboard"] is False
    assert connection.cluster == "a new local Ray started for these actors, 3 CPUs" and connection.workers == 3
    watchdog = connection._watchdog
    if sys.platform.startswith("linux"):
        assert watchdog is not None and watchdog.poll() is None
    connection.close()
    assert fake.calls == ["local", "shutdown"] and connection._watchdog is None
    if watchdog is not None:
        assert watchdog.returncode is not None  # stopped with the Ray it watched


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the watchdog reads /proc")
def test_the_watchdog_command_names_a_module_that_runs(monkeypatch):
    """The watchdog is started as ``python -m MODULE PID``: run that command for a
    process that is gone (a zombie), which it must leave at once and cleanly."""
    monkeypatch.setitem(sys.modules, "ray", RecordingRay())
    connection = RayConnection(None)
    connection.connect()
    command = list(connection._watchdog.args)
    connection.close()
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    try:
        while start_time(gone.pid) is not None:  # not yet a zombie (it is not reaped before wait())
            time.sleep(0.01)
        done = subprocess.run([*command[:-1], str(gone.pid)], capture_output=True, text=True, timeout=60)
    finally:
        gone.wait()
    assert done.returncode == 0, done.stderr


def test_a_ray_session_already_running_is_used_and_left_running(monkeypatch):
    fake = RecordingRay(running=True)
    monkeypatch.setitem(sys.modules, "ray", fake)
    connection = RayConnection("auto")
    assert connection.connect()[1] is False
    assert connection.cluster == "the Ray session already running in this process, 3 CPUs"
    connection.close()
    assert fake.calls == []  # neither started nor shut down
