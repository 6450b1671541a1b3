"""linear-q and dqn everywhere a learner goes: ``train`` (resume, ``--qstar-every``),
``test``, replays recorded and verified, the heatmap's model, the distance to Q*,
the pick-from map, weight files (hostile ones refused in one line), the view a
learner cannot read refused, and the ``[deep]`` extra missing. Tiny networks and
short runs: the learning itself is measured in bench/bench_deep.py."""

from __future__ import annotations

import hashlib
import io
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.function_values import N_FEATURES
from uarm_tui.learn.network_config import NetworkConfig
from uarm_tui.learn.qstar import QStar, distance
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.storage import load_table
from uarm_tui.replay.format import load_replay
from uarm_tui.replay.verify import verify_replay
from uarm_tui.sim.factory import PickPlaceEnv, scene_from_mapping
from uarm_tui.ui.models.heatmap_model import heat_views
from uarm_tui.ui.models.pickmap_model import pick_map

from cli_helpers import run_cli

pytest.importorskip("torch")
# the in-process runs share one model per scene (conftest.py): both learners' Q* measures walk one graph
pytestmark = pytest.mark.usefixtures("shared_models")

CONFIG = """[scene]
observation = "features"

[learn.network]
hidden_units = 8
batch_size = 8
learning_starts = 16
replay_size = 500
"""


@pytest.fixture
def config(tmp_path: Path) -> Path:
    path = tmp_path / "feat.toml"
    path.write_text(CONFIG)
    return path


def train(capsys, config: Path, out: Path, agent: str, *extra: str) -> dict:
    rc, stdout, err = run_cli(
        capsys, "train", "--config", str(config), "--agent", agent, "--out-dir", str(out / "t"),
        "--replays-dir", str(out / "r"), "--json", *extra,
    )
    assert rc == 0, err
    return json.loads(stdout)


@pytest.mark.parametrize("agent", ["linear-q", "dqn"])
def test_train_test_record_verify_and_qstar(agent, capsys, config, tmp_path) -> None:
    result = train(capsys, config, tmp_path, agent, "--episodes", "30", "--record-every", "15", "--qstar-every", "10")
    table = Path(result["table"])
    loaded = load_table(table)
    assert loaded.agent == agent and loaded.manifest["values_kind"] == ("linear" if agent == "linear-q" else "dqn")
    assert result["visited_states"] == len(loaded.values) > 0
    assert table.stat().st_size < 1_000_000
    rows = table.with_name(table.stem + ".optimum.csv").read_text().splitlines()
    assert rows[0] == "episode,greedy_optimal,q_distance" and [r.split(",")[0] for r in rows[1:]] == ["10", "20", "30"]

    record = tmp_path / "greedy.jsonl"
    rc, _, err = run_cli(capsys, "test", "--config", str(config), "--table", str(table), "--record", str(record))
    assert rc == 0, err
    first = load_replay(record).steps[0]
    env = PickPlaceEnv(loaded.scene)
    assert first.obs == env.start_obs  # a record keeps the state code of the feature vector
    assert first.q_values == tuple(loaded.values.action_values(env.observe(env.start_obs)).tolist())
    replays = sorted((tmp_path / "r").glob("*.jsonl"))
    assert len(replays) >= 3  # every 15 and the test
    for path in [record, *replays]:
        v = verify_replay(load_replay(path))
        assert v.ok, v.summary()


GUIDED = CONFIG.replace('observation = "features"\n', 'observation = "features"\nactions = "relative"\n\n[scene.layout]\nobject = "random"\n') + (
    'novelty = "egocentric"\nguide = 0.5\nuntried_first = false\n'
)


@pytest.mark.parametrize("agent", ["linear-q", "dqn"])
def test_a_guided_run_is_deterministic_and_its_replays_verify(agent, capsys, tmp_path) -> None:
    config = tmp_path / "guided.toml"
    config.write_text(GUIDED)
    # episodes 3, 6 and 9 recorded: the guide (every other episode, test_learn_novelty) plays 6, the learner 3 and 9
    runs = [train(capsys, config, tmp_path / k, agent, "--episodes", "9", "--record-every", "3") for k in "ab"]
    a, b = (load_table(r["table"]).values.to_arrays() for r in runs)
    assert all(a[k].tobytes() == b[k].tobytes() for k in a)
    assert Path(runs[0]["csv"]).read_bytes() == Path(runs[1]["csv"]).read_bytes()
    replays = sorted((tmp_path / "a" / "r").glob("*.jsonl"))
    assert len(replays) >= 4
    for path in replays:  # the guide's choices are not the network's: replayed as recorded
        v = verify_replay(load_replay(path))
        assert v.ok, v.summary()


def test_dqn_is_deterministic_and_resumes(capsys, config, tmp_path) -> None:
    a = train(capsys, config, tmp_path / "a", "dqn", "--episodes", "25", "--no-replays")
    b = train(capsys, config, tmp_path / "b", "dqn", "--episodes", "25", "--no-replays")
    ta, tb = load_table(a["table"]), load_table(b["table"])
    arrays_a, arrays_b = ta.values.to_arrays(), tb.values.to_arrays()
    assert all(arrays_a[k].tobytes() == arrays_b[k].tobytes() for k in arrays_a)
    assert Path(a["csv"]).read_bytes() == Path(b["csv"]).read_bytes()
    other = train(capsys, config, tmp_path / "c", "dqn", "--episodes", "25", "--no-replays", "--seed", "1")
    assert load_table(other["table"]).values.to_arrays()["online"].tobytes() != arrays_a["online"].tobytes()

    rc, stdout, err = run_cli(
        capsys, "train", "--config", str(config), "--table", a["table"], "--force", "--episodes", "20", "--no-replays", "--json",
    )
    assert rc == 0, err
    resumed = load_table(a["table"])
    assert resumed.progress["episodes"] == 45 and resumed.agent == "dqn"
    # which pairs were tried is not saved: the resumed part explored by epsilon alone (docs/learners.md)
    assert load_table(a["table"]).learn.network.untried_first is False and ta.learn.network.untried_first is True
    assert int(resumed.values.to_arrays()["counters"][1]) > int(arrays_a["counters"][1])  # gradient steps went on


def test_the_dashboard_models_and_qstar_read_a_network() -> None:
    scene = scene_from_mapping({"observation": "features"})
    env = PickPlaceEnv(scene)
    learn = LearnConfig(max_episodes=20, min_episodes=0, network=NetworkConfig(hidden_units=8, learning_starts=8, batch_size=4))
    run = TrainingRun(env, RunState(learn, 0, "dqn"))
    for _ in range(20):
        run.run_one()
    values = run.values
    code = env.start_obs
    q = values.action_values(env.observe(code))
    heat = heat_views(env.lattice, env.codec, values, code, "t", env.observe, env.view)
    cells = {c.key: c.value for c in heat.actions.cells()}
    assert [cells[a] for a in range(values.n_actions)] == pytest.approx(q.tolist())
    assert heat.actions.best == int(np.argmax(q))
    qs = QStar.compute(env, learn.discount)
    a = int(np.argmax(q))
    assert distance(values, env, learn.discount, qs) >= abs(q[a] - qs.value(code, a)) - 1e-12
    (mark,) = pick_map(run).marks
    t = env.transition(code, a)
    assert mark.actions >= 1 and (mark.success or not t.success or mark.actions > 1)


def rewrite(path: Path, change) -> None:
    """Rewrite a table file's arrays and manifest (checksum recomputed), as a hostile editor would."""
    with zipfile.ZipFile(path) as z:
        arrays = {n[:-4]: np.load(io.BytesIO(z.read(n)), allow_pickle=False) for n in z.namelist()}
    manifest = json.loads(arrays.pop("manifest").tobytes())
    change(arrays, manifest)
    digest = hashlib.sha256(b"".join(np.ascontiguousarray(arrays[k]).tobytes() for k in arrays)).hexdigest()
    manifest["checksum"] = digest
    buffer = io.BytesIO()
    np.savez(buffer, **arrays, manifest=np.frombuffer(json.dumps(manifest).encode(), dtype=np.uint8))
    path.write_bytes(buffer.getvalue())


def _nan(arrays, manifest) -> None:
    arrays["online"] = arrays["online"].copy()
    arrays["online"][3] = np.nan


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda a, m: a.update(online=a["online"][:-1]), "online has shape"),
        (lambda a, m: m.update(layers=[N_FEATURES, 9999999, 62]), "layers must be"),
        (lambda a, m: m.update(layers=[N_FEATURES, 7, 62]), "online has shape"),
        (lambda a, m: m.update(features=["gripper_x"]), "feature layout"),
        (lambda a, m: a.pop("target"), "missing target.npy"),
        (_nan, "NaN"),
    ],
    ids=["short", "huge-layer", "other-layers", "features", "missing", "nan"],
)
def test_hostile_weight_files_are_refused_in_one_line(change, message, capsys, config, tmp_path) -> None:
    result = train(capsys, config, tmp_path, "dqn", "--episodes", "3", "--no-replays")
    path = Path(result["table"])
    rewrite(path, change)
    rc, out, err = run_cli(capsys, "test", "--config", str(config), "--table", str(path))
    assert rc == 2 and err.count("\n") == 1 and message in err and str(path) in err, err


def test_a_pickled_member_is_refused(capsys, config, tmp_path) -> None:
    result = train(capsys, config, tmp_path, "dqn", "--episodes", "3", "--no-replays")
    path = Path(result["table"])
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    buffer = io.BytesIO()
    np.save(buffer, np.array([object()], dtype=object), allow_pickle=True)
    members["counters.npy"] = buffer.getvalue()
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    rc, _, err = run_cli(capsys, "test", "--config", str(config), "--table", str(path))
    assert rc == 2 and "object arrays are refused" in err and err.count("\n") == 1


def test_a_learner_that_cannot_read_the_view_is_refused(capsys, config, tmp_path) -> None:
    rc, _, err = run_cli(capsys, "train", "--config", str(config), "--agent", "qlearning", "--out-dir", str(tmp_path))
    assert rc == 2 and err.count("\n") == 1 and "linear-q, dqn" in err
    chosen = tmp_path / "ego.toml"
    chosen.write_text('[scene]\nobservation = "egocentric"\nactions = "relative"\n')
    rc, _, err = run_cli(capsys, "train", "--config", str(chosen), "--agent", "dqn", "--out-dir", str(tmp_path))
    assert rc == 2 and err.count("\n") == 1 and 'observation = "features"' in err
    assert not list(tmp_path.glob("*.npz"))


def test_a_function_learner_on_a_scene_whose_view_nobody_chose_reads_the_features(capsys, tmp_path) -> None:
    rc, stdout, err = run_cli(capsys, "train", "--agent", "linear-q", "--episodes", "3", "--out-dir", str(tmp_path), "--no-replays", "--json")
    assert rc == 0, err
    loaded = load_table(json.loads(stdout)["table"])
    assert loaded.scene.features and loaded.agent == "linear-q"
    rc, _, err = run_cli(capsys, "test", "--table", json.loads(stdout)["table"], "--quiet")
    assert rc == 0, err


def test_without_the_deep_extra_dqn_says_how_to_install_it(config, tmp_path) -> None:
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "from uarm_tui.cli import main\n"
        f"sys.exit(main(['train', '--config', {str(config)!r}, '--agent', 'dqn', '--out-dir', {str(tmp_path)!r}]))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "pip install 'uarm-tui[deep]'" in p.stderr and "Traceback" not in p.stderr


def test_a_dqn_manifest_records_what_its_exact_bytes_depend_on(tmp_path, monkeypatch):
    """Issue 32: the torch build, ATen's CPU capability and the BLAS, read back from the saved
    file and checked against torch's own report (and the pinning variables as set)."""
    import re

    import torch

    monkeypatch.setenv("MKL_CBWR", "COMPATIBLE")
    (tmp_path / "f.toml").write_text('[scene]\nobservation = "features"\n[learn.network]\nhidden_units = 4\n')
    from cli_helpers import cli

    rc, out, err = cli("train", "--agent", "dqn", "--config", str(tmp_path / "f.toml"), "--episodes", "3", "--no-replays",
                       "--out-dir", str(tmp_path), "--name", "k", "--quiet")
    assert rc == 0, err
    kernels = load_table(tmp_path / "k.npz").manifest["kernels"]
    assert kernels["torch"] == torch.__version__
    assert kernels["aten_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert kernels["blas"] == re.search(r"BLAS_INFO=([^,\s]+)", torch.__config__.show()).group(1)
    assert kernels["MKL_CBWR"] == "COMPATIBLE" and kernels["ATEN_CPU_CAPABILITY"] is None
