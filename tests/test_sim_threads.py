"""Simulators built and dropped in one thread while another collects garbage.

The dashboard simulates in worker threads (preparing a scene, the training
session) while the UI thread's garbage collector runs. Pymunk's wrappers are
reference cycles, so a collector in one thread once freed a body whose space
another thread was freeing: Chipmunk aborted the process. A subprocess, since
the failure is a crash."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import gc, threading
    from uarm_tui.sim.config import SceneConfig
    from uarm_tui.sim.physics import World

    scene = SceneConfig()
    done = threading.Event()

    def work():
        for _ in range(300):
            world = World(scene)
            # one contact-free move (the probe) and one that knocks the object (a resolving rig)
            world.move((0.2, 0.0, 0.05), (0.2, 0.05, 0.05), False, None, (0.2, 0.1))
            world.move((0.2, 0.0, 0.01), (0.2, 0.2, 0.01), False, None, (0.2, 0.1))
            del world
        done.set()

    thread = threading.Thread(target=work)
    thread.start()
    while not done.is_set():
        gc.collect()
    thread.join()
    print("ok")
    """
)


def test_worlds_dropped_in_a_worker_while_the_main_thread_collects_do_not_crash() -> None:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "ok"
