"""Weight files of the function learners: ``NAME.npz`` of named arrays and a JSON manifest.

The same rules as the tables (``storage.py``): saved atomically, never pickled
(``torch.save`` pickles, so it is not used), and loaded only after every
member's ``.npy`` header has been checked against the shapes that the
manifest's architecture implies, before any array is read or any network
built. The manifest carries the format, the learner's ``kind`` and ``agent``,
the architecture (``layers``), the feature layout (``features``), the scene and
its digest, the ``[learn]`` settings, the seed, the progress and a checksum of
the arrays (sha256 over each array's bytes in name order).
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import io
import json
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.lib import format as npy_format

from uarm_tui import __version__
from uarm_tui.atomic import PreparedFile, prepare_atomic
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import FUNCTION_AGENTS, LearnConfig, learn_from_mapping
from uarm_tui.learn.storage import _check_file, _read_header, _read_manifest, check_progress, require_scene
from uarm_tui.settings import SEED_RANGE, check_number, one_line, show_value
from uarm_tui.sim.config import SceneConfig, scene_from_mapping
from uarm_tui.sim.features import FEATURE_NAMES, N_FEATURES
from uarm_tui.sim.interface import space_sizes

FORMAT = "uarm-tui-weights"
FORMAT_VERSION = 1
KINDS = {"linear-q": "linear", "dqn": "dqn"}
_REQUIRED: dict[str, type] = {
    "format": str, "format_version": int, "package_version": str, "kind": str, "agent": str, "scene": dict,
    "scene_digest": str, "learn": dict, "seed": int, "progress": dict, "checksum": str, "created": str,
    "n_features": int, "n_actions": int, "layers": list, "features": list,
}


def is_weights_file(path: Path) -> bool:
    """Does ``path`` hold weights (a manifest of :data:`FORMAT`) rather than a table?
    Reads only the manifest; any failure says no (the table loader then explains)."""
    try:
        with zipfile.ZipFile(path) as archive:
            info = archive.getinfo("manifest.npy")
            if info.file_size > 1_000_000:
                return False
            with archive.open(info) as handle:
                raw = npy_format.read_array(handle, allow_pickle=False).tobytes()
        return json.loads(raw.decode("utf-8")).get("format") == FORMAT
    except Exception:  # a table, a damaged file, anything else: not ours to judge here
        return False


def _checksum(arrays: Mapping[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        h.update(name.encode() + b"\0" + np.ascontiguousarray(arrays[name]).tobytes())
    return h.hexdigest()


def prepare_weights(path: Path, agent: Any, manifest: dict[str, Any]) -> PreparedFile:
    """Write ``agent``'s arrays and ``manifest`` (scene, learn, seed, progress, ...)
    under a temporary name; ``commit()`` makes the file appear."""
    path = Path(path)
    expected = type(agent).expected_arrays(agent.n_features, agent.n_actions, agent.config.network)
    arrays = {name: np.ascontiguousarray(a, dtype=expected[name][0]) for name, a in agent.to_arrays().items()}
    full = dict(manifest)
    full.update(
        format=FORMAT, format_version=FORMAT_VERSION, package_version=__version__, kind=agent.kind, agent=agent.name,
        n_features=int(agent.n_features), n_actions=int(agent.n_actions), features=list(FEATURE_NAMES),
        layers=list(agent.config.network.layer_sizes(agent.n_features, agent.n_actions)), checksum=_checksum(arrays),
    )
    full.setdefault("created", datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))
    try:
        text = json.dumps(full, sort_keys=True, allow_nan=False)
    except ValueError as exc:
        raise UarmError(f"cannot save weights: {one_line(exc)}", path) from None
    buffer = io.BytesIO()
    np.savez(buffer, manifest=np.frombuffer(text.encode("utf-8"), dtype=np.uint8), **arrays)
    data = buffer.getvalue()
    return prepare_atomic(path, lambda h: h.write(data))


@dataclasses.dataclass(frozen=True)
class LoadedWeights:
    """A validated weights file: its arrays (not yet in any network) and what they were made with."""

    arrays: dict[str, np.ndarray]
    manifest: dict[str, Any]
    path: Path
    scene: SceneConfig
    learn: LearnConfig

    @property
    def agent(self) -> str:
        return str(self.manifest["agent"])

    @property
    def seed(self) -> int:
        return int(self.manifest["seed"])


def load_weights(path: Path | str, expected_of: Any, scene: SceneConfig | None = None) -> LoadedWeights:
    """Read and validate a weights file. ``expected_of(agent, n_features, n_actions,
    network)`` gives the arrays that agent writes (``name -> (dtype, shape)``).
    Any problem, whatever the bytes, is a one-line :class:`UarmError`."""
    path = Path(path)
    size = _check_file(path)
    try:
        with zipfile.ZipFile(path) as archive:
            names = {info.filename: info for info in archive.infolist()}
            if "manifest.npy" not in names:
                raise UarmError("not a uarm-tui weights file (missing manifest.npy)", path)
            header = _checked_header(path, archive, names["manifest.npy"], "manifest", size)
            manifest = _read_manifest(path, archive, header)
            made_for, learn = _check_manifest(path, manifest, scene)
            expected = expected_of(manifest["agent"], N_FEATURES, manifest["n_actions"], learn.network)
            members = {f"{name}.npy" for name in expected} | {"manifest.npy"}
            if set(names) != members:
                missing = sorted(members - set(names))
                what = f"missing {missing[0]}" if missing else f"unexpected member {sorted(set(names) - members)[0]}"
                raise UarmError(f"weights do not match the architecture {manifest['layers']} ({what})", path)
            for name, (dtype, shape) in expected.items():
                h = _checked_header(path, archive, names[f"{name}.npy"], name, size)
                if h.dtype != np.dtype(dtype) or h.shape != shape:
                    raise UarmError(f"{name}: expected a {dtype} array of shape {shape}, found {h.dtype} {h.shape}", path)
            arrays = {}
            for name in expected:
                with archive.open(f"{name}.npy") as handle:
                    arrays[name] = npy_format.read_array(handle, allow_pickle=False)
    except zipfile.BadZipFile:
        raise UarmError("not a uarm-tui weights file (not a valid .npz archive; truncated or corrupt?)", path) from None
    except UarmError:
        raise
    except (OSError, EOFError, ValueError, RuntimeError, NotImplementedError, OverflowError) as exc:
        raise UarmError(f"corrupt weights file ({type(exc).__name__}: {one_line(exc, 120)})", path) from None
    if _checksum(arrays) != manifest["checksum"]:
        raise UarmError("checksum mismatch: the weights were changed or damaged", path)
    for name, a in arrays.items():
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise UarmError(f"{name}: contains NaN or infinity", path)
    return LoadedWeights(arrays, manifest, path, made_for, learn)


def _checked_header(path: Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo, member: str, file_size: int) -> Any:
    if info.compress_type != zipfile.ZIP_STORED:
        raise UarmError(f"{member}: compressed members are not accepted", path)
    if info.file_size > file_size:
        raise UarmError(f"{member}: claims {info.file_size} bytes, more than the whole file", path)
    with archive.open(info) as handle:
        header = _read_header(path, member, handle)
        offset = handle.tell()
    if header.dtype.hasobject:
        raise UarmError(f"{member}: object arrays are refused (they would need pickle)", path)
    if offset + header.data_bytes != info.file_size:
        raise UarmError(f"{member}: size does not match its shape {header.shape} (truncated?)", path)
    return header


def _check_manifest(path: Path, m: dict[str, Any], scene: SceneConfig | None) -> tuple[SceneConfig, LearnConfig]:
    if m.get("format") != FORMAT:
        raise UarmError(f"not a uarm-tui weights file (format {m.get('format')!r}, expected {FORMAT!r})", path)
    if m.get("format_version") != FORMAT_VERSION:
        raise UarmError(f"unsupported weights format version {m.get('format_version')!r}; this uarm-tui reads {FORMAT_VERSION}", path)
    for key, kind in _REQUIRED.items():
        value = m.get(key)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise UarmError(f"manifest: {key} is missing or not a {kind.__name__}", path)
    if m["agent"] not in FUNCTION_AGENTS or KINDS[m["agent"]] != m["kind"]:
        raise UarmError(f"manifest: unknown agent {show_value(m['agent'])} of kind {show_value(m['kind'])} (known: {', '.join(FUNCTION_AGENTS)})", path)
    check_progress(path, m["progress"])
    check_number("seed", m["seed"], SEED_RANGE, True, f"{path}: manifest")
    if m["features"] != list(FEATURE_NAMES) or m["n_features"] != N_FEATURES:
        raise UarmError("manifest: made for another feature layout than this uarm-tui's (features)", path)
    made_for = scene_from_mapping(m["scene"], f"{path}: manifest")
    if made_for.digest() != m["scene_digest"]:
        raise UarmError("manifest: scene does not match its scene_digest (edited or damaged)", path)
    if not made_for.features:
        raise UarmError('manifest: its scene does not use observation = "features"', path)
    if scene is not None:
        require_scene(made_for, scene, path)
    _, n_actions = space_sizes(made_for)
    if m["n_actions"] != n_actions:
        raise UarmError(f"manifest says {m['n_actions']} actions, its scene has {n_actions}", path)
    learn = learn_from_mapping(m["learn"], f"{path}: manifest")
    if m["layers"] != list(learn.network.layer_sizes(N_FEATURES, n_actions)):
        raise UarmError(f"manifest: layers {show_value(m['layers'])} do not match its learn.network settings", path)
    return made_for, learn
