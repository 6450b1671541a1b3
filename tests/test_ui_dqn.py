"""The dashboard with a network learner (issue 32): the heatmap shows the network's
values, read in one batched pass, and the frames read the network a bounded
number of times, whatever the lattice's size (counted calls, not time)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.network_config import NetworkConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.storage import save_table
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.models.heatmap_model import heat_views

pytest.importorskip("torch")

SCENE = dataclasses.replace(SceneConfig(), observation="features")
# learning from the 20th transition on, so that 40 episodes train the network for real
LEARN = LearnConfig(min_episodes=40, max_episodes=40, network=NetworkConfig(learning_starts=20))


@pytest.fixture(scope="module")
def trained() -> tuple[PickPlaceEnv, TrainingRun]:
    env = PickPlaceEnv(SCENE, model=SceneModel(SCENE))
    run = TrainingRun(env, RunState(LEARN, 0, "dqn"))
    for _ in run.episodes():
        pass
    assert run.values.gradient_steps > 0
    return env, run


def numpy_network(path) -> "callable":
    """The saved online network as a numpy float64 function: the file's flat weights
    cut by the shapes of its manifest's layers (Linear weight (out, in), bias (out,)),
    ReLU between layers; nothing of torch."""
    import json

    with np.load(path, allow_pickle=False) as npz:
        manifest = json.loads(npz["manifest"].tobytes().decode("utf-8"))
        flat = np.array(npz["online"], dtype=np.float64)
    sizes = manifest["layers"]
    layers, at = [], 0
    for fan_in, fan_out in zip(sizes, sizes[1:]):
        w = flat[at:at + fan_in * fan_out].reshape(fan_out, fan_in)
        at += fan_in * fan_out
        b = flat[at:at + fan_out]
        at += fan_out
        layers.append((w, b))
    assert at == flat.size

    def forward(x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=np.float64)
        for k, (w, b) in enumerate(layers):
            h = w @ h + b
            if k < len(layers) - 1:
                h = np.maximum(h, 0.0)
        return h

    return forward


def test_the_heatmap_of_a_network_is_an_independent_forward_pass_of_its_saved_weights(trained, tmp_path):
    env, run = trained
    path = save_table(tmp_path / "dqn.npz", run.values, run.manifest())
    forward = numpy_network(path)
    code = env.start_obs
    heat = heat_views(env.lattice, env.codec, run.values, code, "start", env.observe, env.view)
    state = env.codec.decode(code)

    here = forward(env.observe(code))
    shown = {c.key: c.value for c in heat.actions.cells()}
    assert sorted(shown) == list(range(env.action_space.n))
    assert np.allclose([shown[a] for a in sorted(shown)], here, atol=1e-4, rtol=0)  # float32 against float64
    # the greedy mark is the test policy's own choice (one state, read as the learner reads it)
    assert heat.actions.best == run.values.greedy_action(env.observe(code))

    lattice = env.lattice
    nx, ny, nz = lattice.shape
    expected = {}
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                cell = lattice.cell(ix, iy, iz)
                expected[cell] = float(forward(env.observe(env.codec.encode(state._replace(gripper=cell)))).max())
    cells = {c.key: c.value for c in heat.positions.cells()}
    assert sorted(cells) == sorted(expected) and len(cells) == nx * ny * nz
    assert max(abs(cells[k] - expected[k]) for k in expected) < 1e-4
    assert len(set(np.round(list(expected.values()), 3))) > 10  # a trained network: the cells really differ
    # the gripper's own cell is exactly the best of the action view
    assert cells[state.gripper] == max(shown.values())
    best = max(expected.values())
    assert expected[heat.positions.best] > best - 1e-4  # the marked best cell is the best (up to rounding)


def count_passes(values) -> tuple[list[int], "callable"]:
    """Every forward pass of the online network, as the rows it was given (1: one state)."""
    rows: list[int] = []

    def hook(module, inputs, output):
        x = inputs[0]
        rows.append(1 if x.dim() == 1 else int(x.shape[0]))

    handle = values.online.register_forward_hook(hook)
    return rows, handle.remove


def test_a_heatmap_reads_the_network_twice_whatever_the_lattice_one_state_and_one_batch(trained):
    """Cell by cell the position view took one forward pass per lattice cell (224 on the
    default scene: most of a frame's cost with dqn); now one state and one batch."""
    env, run = trained
    rows, remove = count_passes(run.values)
    try:
        heat_views(env.lattice, env.codec, run.values, env.start_obs, "start", env.observe, env.view)
    finally:
        remove()
    cells = int(np.prod(env.lattice.shape))
    assert rows == [1, cells - 1]  # the state itself, then every other cell at once


def test_a_session_frame_reads_the_network_twice_and_reuses_it_at_full_speed(trained, monkeypatch):
    """The frame between episodes reads the network for its heatmap in two passes; a
    full-speed frame within HEAT_INTERVAL of the last reuses it (no pass at all)."""
    from uarm_tui.ui.models import session as session_module
    from uarm_tui.ui.models.live_frame import ready_frame
    from uarm_tui.ui.models.session import TrainingSession

    monkeypatch.setattr(session_module, "HEAT_INTERVAL", 1e9)  # "within the interval", however slow the machine
    env, run = trained
    session = TrainingSession(env, RunState(LEARN, 0, "dqn", values=run.values.copy()))
    rows, remove = count_passes(session.run_.values)
    try:
        session.between_frame(ready_frame(env, "ready"))
        first = list(rows)
        session.between_frame(ready_frame(env, "ready"), fresh=False)
    finally:
        remove()
    assert first == [1, int(np.prod(env.lattice.shape)) - 1]
    assert rows == first
