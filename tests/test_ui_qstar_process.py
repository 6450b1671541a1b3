"""Q* computed in a process of its own (issue 32: on a thread it held the training
worker's GIL for the 15-25 s it takes, most of a dqn run): the same Q* as computed
here, sent back without pickle, refused when malformed, stopped at once on quit."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from uarm_tui.learn.qstar import QStar
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.ui.models import qstar_watch
from uarm_tui.ui.models.qstar_process import QStarProcess, answer_bytes, from_answer

# a low space (gripper up to 0.06 m): 85 reachable states, a quarter of a second of physics
SMALL = SceneConfig(z_range=(0.0, 0.06), start=(-0.30, -0.10, 0.06))
DISCOUNT = 0.8


@pytest.fixture(autouse=True)
def fresh_watches(monkeypatch):
    """Each test its own watches (they are one per scene and discount in a process)."""
    monkeypatch.setattr(qstar_watch, "_WATCHES", {})


def sizes(scene: SceneConfig) -> tuple[int, int]:
    env = PickPlaceEnv(scene)
    return env.codec.n, int(env.action_space.n)


def test_qstar_from_its_process_is_qstar_computed_here():
    here = QStar.compute(PickPlaceEnv(SMALL), DISCOUNT)
    there = QStarProcess(SMALL, DISCOUNT, *sizes(SMALL)).result()
    assert there.index == here.index and list(there.index) == list(here.index)
    assert np.array_equal(there.q, here.q) and there.q.dtype == np.float64
    assert (there.start, there.sweeps, there.discount) == (here.start, here.sweeps, here.discount)


def test_the_watch_computes_qstar_elsewhere_not_on_this_process_threads(monkeypatch):
    """Q* computed on this process's thread would call the patched QStar.compute here."""
    here = QStar.compute(PickPlaceEnv(SMALL), DISCOUNT)

    def refuse(*args, **kwargs):
        raise AssertionError("Q* computed in the dashboard's process")

    monkeypatch.setattr(QStar, "compute", refuse)
    watch = qstar_watch.QStarWatch.of(SMALL, DISCOUNT, *sizes(SMALL))
    watch.compute()
    assert watch.ready, watch.note
    assert np.array_equal(watch.qstar.q, here.q) and watch.note == f"Q* of {len(here.index)} reachable states"


def test_an_answer_of_the_wrong_shape_is_refused():
    q = QStar(DISCOUNT, 7, {7: 0, 9: 1}, np.zeros((2, 4)), 3)
    assert from_answer(answer_bytes(q), 10, 4).index == {7: 0, 9: 1}
    with pytest.raises(ValueError, match="wrong shape"):
        from_answer(answer_bytes(q), 10, 5)  # another scene's actions
    with pytest.raises(ValueError, match="wrong shape"):
        from_answer(answer_bytes(q), 1, 4)  # more states than the scene has
    with pytest.raises(ValueError, match="first state"):
        from_answer(answer_bytes(QStar(DISCOUNT, 9, {7: 0, 9: 1}, np.zeros((2, 4)), 3)), 10, 4)


def test_an_answer_larger_than_the_scene_allows_is_not_read(monkeypatch):
    from uarm_tui.ui.models import qstar_process

    monkeypatch.setattr(qstar_process, "HEADROOM", 0)  # here only: the bound is then 8 bytes a value
    process = QStarProcess(SMALL, DISCOUNT, 1, 1)  # sized for one state and one action: far too small
    with pytest.raises(RuntimeError, match="longer than 16 bytes"):
        process.result()


def test_quitting_stops_a_computation_under_way_and_leaves_qstar_to_compute_later():
    """The default scene takes 15-25 s: stopped, its waiting thread ends at once."""
    default = SceneConfig()
    watch = qstar_watch.QStarWatch.of(default, DISCOUNT, *sizes(default))
    waiting = threading.Thread(target=watch.compute)
    waiting.start()
    for _ in range(1000):  # until the process exists
        if watch._process is not None:
            break
        waiting.join(0.01)
    process = watch._process
    assert process is not None
    qstar_watch.stop_all()
    waiting.join(10)
    assert not waiting.is_alive() and not process._proc.is_alive()
    assert not watch.ready and watch.note == "Q* is being computed" and watch._process is None  # not "failed": computed again if asked
