"""Table files: round trip, size, and every way a file can be wrong (one clear error each)."""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from numpy.lib import format as npy_format

from uarm_tui.atomic import is_temporary
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.storage import FORMAT, FORMAT_VERSION, load_table, make_manifest, save_table, table_checksum
from uarm_tui.learn.run import TrainingRun
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.learn.run_state import RunState

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def trained():
    env = PickPlaceEnv()
    trainer = TrainingRun(env, RunState(LearnConfig(), 3))
    for _ in trainer.episodes(budget=60):
        pass
    return trainer


def _manifest(trainer: TrainingRun) -> dict:
    return make_manifest(
        trainer.env.scene, trainer.learn, trainer.seed, "qlearning", dataclasses.asdict(trainer.progress), trainer.stop_reason
    )


@pytest.fixture
def saved(tmp_path, trained):
    return save_table(tmp_path / "t.npz", trained.values, _manifest(trained))


def _members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as z:
        return {n: z.read(n) for n in z.namelist()}


def _rewrite(path: Path, arrays: dict[str, np.ndarray], compress: bool = False) -> None:
    buf = io.BytesIO()
    (np.savez_compressed if compress else np.savez)(buf, **arrays)
    path.write_bytes(buf.getvalue())


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def _with_manifest(path: Path, **changes) -> None:
    a = _arrays(path)
    m = json.loads(a["manifest"].tobytes())
    m.update(changes)
    a["manifest"] = np.frombuffer(json.dumps(m).encode(), dtype=np.uint8)
    _rewrite(path, a)


def _refused(path: Path, *words: str, scene: SceneConfig | None = None) -> str:
    with pytest.raises(UarmError) as info:
        load_table(path, scene)
    message = str(info.value)
    assert message.startswith(str(path)), message
    assert "\n" not in message
    for w in words:
        assert w in message, message
    return message


def test_round_trip_keeps_every_value_and_the_manifest(saved, trained):
    loaded = load_table(saved, SceneConfig())
    assert loaded.values == trained.values
    assert loaded.values.n_states == trained.values.n_states
    m = loaded.manifest
    assert m["format"] == FORMAT and m["format_version"] == FORMAT_VERSION
    assert m["checksum"] == table_checksum(trained.values)
    assert m["progress"]["episodes"] == 60 and m["seed"] == 3 and m["agent"] == "qlearning"
    for key in ("package_version", "scene", "scene_digest", "learn", "stop_reason", "created"):
        assert key in m
    assert loaded.learn == trained.learn and loaded.scene == SceneConfig()
    assert not [p for p in saved.parent.iterdir() if is_temporary(p)]


def test_only_plain_arrays_are_stored(saved):
    a = _arrays(saved)
    assert set(a) == {"states", "values", "manifest"}
    assert a["states"].dtype == np.int64 and a["values"].dtype == np.float64 and a["manifest"].dtype == np.uint8
    assert a["values"].shape == (len(a["states"]), 62)


def test_shipped_default_table_is_small_and_valid():
    for path in (REPO / "saved_tables" / "default.npz", REPO / "uarm_tui" / "data" / "default.npz"):
        assert path.stat().st_size < 1_000_000
        loaded = load_table(path, SceneConfig())
        assert loaded.manifest["stopped_by_rule"] is True
        assert loaded.manifest["seed"] == 0


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda p: p.mkdir(), ("directory",)),
        (lambda p: None, ("no such file",)),
        (lambda p: p.write_bytes(b""), ("empty",)),
        (lambda p: p.write_text("[learn]\nepsilon = 0.1\n"), ("not a valid .npz",)),
    ],
)
def test_not_a_table_at_all(tmp_path, make, words):
    path = tmp_path / "x.npz"
    make(path)
    _refused(path, *words)


def test_truncated_file_is_refused(saved):
    data = saved.read_bytes()
    for cut in (len(data) // 2, len(data) - 10, 100):
        saved.write_bytes(data[:cut])
        _refused(saved)


def test_flipped_byte_in_values_is_refused(saved):
    data = bytearray(saved.read_bytes())
    start = data.find(b"values.npy") + 200  # inside the values member's data
    data[start] ^= 0xFF
    saved.write_bytes(bytes(data))
    _refused(saved)


def test_changed_values_fail_the_checksum(saved):
    a = _arrays(saved)
    a["values"] = a["values"].copy()
    a["values"][0, 0] += 1.0
    _rewrite(saved, a)
    _refused(saved, "checksum")


def test_wrong_kind_of_npz(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, weights=np.zeros(3))
    _refused(path, "not a uarm-tui table")


def test_object_arrays_are_refused_without_unpickling(saved):
    a = _arrays(saved)
    a["states"] = np.array([{"evil": 1}], dtype=object)
    _rewrite(saved, a)
    _refused(saved, "object arrays")


def test_compressed_members_are_refused(saved):
    _rewrite(saved, _arrays(saved), compress=True)
    _refused(saved, "compressed")


def test_wrong_dtype_is_refused(saved):
    a = _arrays(saved)
    a["values"] = a["values"].astype(np.float32)
    _rewrite(saved, a)
    _refused(saved, "values", "float64")


def test_a_huge_declared_shape_is_refused_before_allocating(saved):
    members = _members(saved)
    header = io.BytesIO()
    npy_format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**10, 62)})
    members["values.npy"] = header.getvalue() + np.zeros(62).tobytes()
    with zipfile.ZipFile(saved, "w", zipfile.ZIP_STORED) as z:
        for name, data in members.items():
            z.writestr(name, data)
    _refused(saved, "values")


def test_other_format_and_newer_version(saved):
    data = saved.read_bytes()
    _with_manifest(saved, format="someone-elses-table")
    _refused(saved, "not a uarm-tui table")
    saved.write_bytes(data)
    _with_manifest(saved, format_version=FORMAT_VERSION + 1)
    _refused(saved, "format version", "newer")


def test_missing_manifest_key(saved):
    a = _arrays(saved)
    m = json.loads(a["manifest"].tobytes())
    del m["seed"]
    a["manifest"] = np.frombuffer(json.dumps(m).encode(), dtype=np.uint8)
    _rewrite(saved, a)
    _refused(saved, "seed")


def test_manifest_not_json(saved):
    a = _arrays(saved)
    a["manifest"] = np.frombuffer(b"\xff\xfe not json", dtype=np.uint8)
    _rewrite(saved, a)
    _refused(saved, "manifest")


def test_table_for_another_scene_is_refused(saved):
    other = dataclasses.replace(SceneConfig(), max_actions=50)
    _refused(saved, "different scene", scene=other)


def test_edited_scene_in_manifest_is_refused(saved):
    a = _arrays(saved)
    m = json.loads(a["manifest"].tobytes())
    m["scene"]["max_actions"] = 50
    a["manifest"] = np.frombuffer(json.dumps(m).encode(), dtype=np.uint8)
    _rewrite(saved, a)
    _refused(saved, "scene_digest")


def test_states_outside_the_scene_are_refused(saved):
    a = _arrays(saved)
    a["states"] = a["states"].copy()
    a["states"][-1] = 10**9
    m = json.loads(a["manifest"].tobytes())
    m["checksum"] = __import__("hashlib").sha256(a["states"].tobytes() + a["values"].tobytes()).hexdigest()
    a["manifest"] = np.frombuffer(json.dumps(m).encode(), dtype=np.uint8)
    _rewrite(saved, a)
    _refused(saved, "states")


def test_a_failed_save_keeps_the_old_file(saved, trained, monkeypatch):
    before = saved.read_bytes()

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("uarm_tui.atomic.os.fsync", broken)
    with pytest.raises(UarmError, match="no space"):
        save_table(saved, trained.values, _manifest(trained))
    assert saved.read_bytes() == before
    assert not [p for p in saved.parent.iterdir() if is_temporary(p)]
