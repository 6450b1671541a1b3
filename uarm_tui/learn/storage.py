"""Table files: one ``NAME.npz`` holding a learner's values and a JSON manifest.

Why it is built so: docs/architecture.md, "Module notes", ``learn/storage.py``."""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import io
import json
import math
import tokenize
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.lib import format as npy_format

from uarm_tui import __version__
from uarm_tui.atomic import PreparedFile, check_regular_file, is_temporary, prepare_atomic
from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import LEARNERS, storage_kinds
from uarm_tui.learn.config import LearnConfig, learn_from_mapping
from uarm_tui.learn.values import DEFAULT_KIND, LearnedValues, ValuesKind
from uarm_tui.settings import SEED_RANGE, check_number, one_line, show_value
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import scene_from_mapping, space_sizes

FORMAT = "uarm-tui-qtable"
FORMAT_VERSION = 1
SUFFIX = ".npz"
MAX_TABLE_BYTES = 2 * 1024**3  # far above any lattice we support; refuses absurd files early
MAX_MANIFEST_BYTES = 1_000_000

MANIFEST_MEMBER = ("manifest", (np.dtype("u1"), 1))  # name, (dtype, number of dimensions)
KIND_KEY = "values_kind"  # in the manifest; left out for the default kind (a Q-table)
_REQUIRED: dict[str, type | tuple[type, ...]] = {
    "format": str,
    "format_version": int,
    "package_version": str,
    "scene": dict,
    "scene_digest": str,
    "learn": dict,
    "seed": int,
    "agent": str,
    "progress": dict,
    "checksum": str,
    "created": str,
    "n_states": int,
    "n_actions": int,
}
PROGRESS_KEYS = ("episodes", "successes", "steps", "first_success", "first_optimal")
SHA256_HEX = frozenset("0123456789abcdef")


@dataclasses.dataclass(frozen=True)
class TableHeader:
    """What a table file says of itself (its manifest, checked) and the configs it was made with."""

    manifest: dict[str, Any]
    path: Path
    scene: SceneConfig
    learn: LearnConfig

    @property
    def seed(self) -> int:
        return int(self.manifest["seed"])

    @property
    def learner_name(self) -> str:
        return str(self.manifest["agent"])

    @property
    def episodes(self) -> int:
        return int(self.manifest["progress"]["episodes"])


@dataclasses.dataclass(frozen=True)
class LoadedTable(TableHeader):
    """A validated table file: its header and the learnt values."""

    values: LearnedValues

    @property
    def agent(self) -> str:
        return self.learner_name

    @property
    def progress(self) -> dict[str, Any]:
        """The ``Progress`` fields (episodes, successes, steps, first_success, first_optimal)."""
        return {k: self.manifest["progress"][k] for k in PROGRESS_KEYS}

    @property
    def csv_sha256(self) -> str | None:
        """Digest of the episode CSV committed with this table (``None``: not recorded)."""
        info = self.manifest.get("episode_csv")
        return info["sha256"] if isinstance(info, dict) else None


def _arrays(values: LearnedValues) -> dict[str, np.ndarray]:
    """The values' arrays, contiguous, in their kind's member dtypes."""
    members = _kind(values.kind, None).members
    return {k: np.ascontiguousarray(a, dtype=members[k][0]) for k, a in values.to_arrays().items()}


def _checksum(arrays: Mapping[str, np.ndarray]) -> str:
    return hashlib.sha256(b"".join(a.tobytes() for a in arrays.values())).hexdigest()


def table_checksum(values: LearnedValues) -> str:
    """sha256 (hex) of the arrays' bytes, member after member (a Q-table: the
    little-endian ``states`` bytes followed by the ``values`` bytes)."""
    return _checksum(_arrays(values))


def _kind(kind: object, path: Path | None) -> ValuesKind:
    kinds = storage_kinds()
    spec = kinds.get(kind) if isinstance(kind, str) else None
    if spec is None:
        raise UarmError(f"manifest: unknown values_kind {show_value(kind)} (known: {', '.join(sorted(kinds))})", path)
    return spec


def make_manifest(
    scene: SceneConfig,
    learn: LearnConfig,
    seed: int,
    agent: str,
    progress: Mapping[str, Any],
    stop_reason: str | None,
    **extra: Any,
) -> dict[str, Any]:
    """The caller-supplied part of a manifest; :func:`save_table` adds the rest."""
    return {
        "scene": scene.to_dict(),
        "scene_digest": scene.digest(),
        "learn": learn.to_dict(),
        "seed": int(seed),
        "agent": agent,
        "progress": {k: progress[k] for k in PROGRESS_KEYS},
        "stop_reason": stop_reason,
        **extra,
    }


def prepare_table(path: Path, values: LearnedValues, manifest: dict) -> PreparedFile:
    """Write the table file under a temporary name (see :func:`save_table`);
    ``commit()`` the result to make it appear, e.g. together with its CSV and log."""
    path = Path(path)
    arrays = _arrays(values)
    if MANIFEST_MEMBER[0] in arrays:
        raise ValueError(f"a values array may not be called {MANIFEST_MEMBER[0]!r}")
    full = dict(manifest)
    full.update(
        format=FORMAT,
        format_version=FORMAT_VERSION,
        package_version=__version__,
        checksum=_checksum(arrays),
        **values.manifest_fields(),
    )
    if values.kind != DEFAULT_KIND:
        full[KIND_KEY] = values.kind
    full.setdefault("created", datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))
    try:
        text = json.dumps(full, sort_keys=True, allow_nan=False)
    except ValueError as exc:  # NaN or infinity in the manifest: it would not load back
        raise UarmError(f"cannot save table: {one_line(exc)}", path) from None
    blob = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays, manifest=blob)
    data = buffer.getvalue()
    return prepare_atomic(path, lambda h: h.write(data))


def save_table(path: Path, values: LearnedValues, manifest: dict) -> Path:
    """Write ``values`` atomically as one ``.npz`` (no pickle) with its manifest.

    ``format``, ``format_version``, ``package_version``, ``checksum``, the
    values' ``manifest_fields()`` (a Q-table: ``n_states``, ``n_actions``,
    ``q_init``), ``values_kind`` (unless a Q-table) and ``created`` (unless
    given) are filled in here, so every saved file is self-describing."""
    return prepare_table(path, values, manifest).commit()


def load_table(path: Path | str, scene: SceneConfig | None = None) -> LoadedTable:
    """Read and validate a table file; ``scene`` (if given) must be the one it was made for.

    Any problem, whatever the bytes, is a one-line :class:`UarmError`."""
    path = Path(path)
    size = _check_file(path)
    try:
        with zipfile.ZipFile(path) as archive:
            manifest = _read_manifest(path, archive, size)
            kind = _kind(manifest.get(KIND_KEY, DEFAULT_KIND), path)
            members = {name: (np.dtype(dtype), ndim) for name, (dtype, ndim) in kind.members.items()}
            headers = _check_members(path, archive, size, dict([MANIFEST_MEMBER], **members))
            made_for = _check_manifest(path, manifest, scene)
            n_states, n_actions = space_sizes(made_for)
            _check_sizes(path, manifest, headers, n_states, n_actions, kind)
            arrays = {name: _read_array(path, archive, name, dtype) for name, (dtype, _) in members.items()}
    except zipfile.BadZipFile:
        raise UarmError("not a uarm-tui table (not a valid .npz archive; truncated or corrupt?)", path) from None
    except UarmError:
        raise
    except (OSError, EOFError, ValueError, RuntimeError, NotImplementedError, OverflowError) as exc:
        # zip/npy read failures on damaged bytes (the checks above catch what they can by name)
        raise UarmError(f"corrupt table file ({type(exc).__name__}: {one_line(exc, 120)})", path) from None
    if _checksum(arrays) != manifest["checksum"]:
        raise UarmError("checksum mismatch: the table's arrays were changed or damaged", path)
    learn = learn_from_mapping(manifest["learn"], f"{path}: manifest")
    q_init = learn.q_init
    if "q_init" in manifest:
        q_init = check_number("q_init", manifest["q_init"], _Q_INIT_RANGE, False, f"{path}: manifest")
    try:
        values = kind.load(arrays, dict(manifest, q_init=float(q_init)), n_states, n_actions)
    except ValueError as exc:
        raise UarmError(one_line(exc), path) from None
    return LoadedTable(manifest=manifest, path=path, scene=made_for, learn=learn, values=values)


def load_manifest(path: Path | str) -> tuple[dict[str, Any], SceneConfig]:
    """A table's manifest and the scene it was made for, checked, without reading
    its arrays (a listing of tables). Any problem is a one-line :class:`UarmError`."""
    path = Path(path)
    size = _check_file(path)
    try:
        with zipfile.ZipFile(path) as archive:
            manifest = _read_manifest(path, archive, size)
    except zipfile.BadZipFile:
        raise UarmError("not a uarm-tui table (not a valid .npz archive; truncated or corrupt?)", path) from None
    except (OSError, EOFError, ValueError, RuntimeError, NotImplementedError, OverflowError) as exc:
        raise UarmError(f"corrupt table file ({type(exc).__name__}: {one_line(exc, 120)})", path) from None
    return manifest, _check_manifest(path, manifest, None)


def _check_file(path: Path) -> int:
    if is_temporary(path):
        raise UarmError("is the temporary file of a save that was interrupted (.NAME.tmp-...), not a table", path)
    size = check_regular_file(path, "table file").st_size
    try:
        with path.open("rb"):
            pass
    except PermissionError:
        raise UarmError("permission denied", path) from None
    except OSError as exc:
        raise UarmError(exc.strerror or str(exc), path) from None
    if size == 0:
        raise UarmError("empty file, not a table", path)
    if size > MAX_TABLE_BYTES:
        raise UarmError(f"too large for a table file ({size} bytes; at most {MAX_TABLE_BYTES})", path)
    return size


@dataclasses.dataclass(frozen=True)
class _Header:
    shape: tuple[int, ...]
    dtype: np.dtype
    data_bytes: int


def _check_members(
    path: Path, archive: zipfile.ZipFile, file_size: int, members: Mapping[str, tuple[np.dtype, int]]
) -> dict[str, _Header]:
    """Each member's .npy header (``members``: name -> dtype, dimensions), checked without reading its data."""
    names = {info.filename: info for info in archive.infolist()}
    expected = {f"{m}.npy" for m in members}
    if set(names) != expected:
        missing = sorted(expected - set(names))
        what = f"missing {missing[0]}" if missing else f"unexpected member {sorted(set(names) - expected)[0]}"
        raise UarmError(f"not a uarm-tui table ({what})", path)
    headers = {}
    for member, (dtype, ndim) in members.items():
        headers[member] = _check_member(path, archive, names[f"{member}.npy"], member, dtype, ndim, file_size)
    return headers


def _check_member(
    path: Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo, member: str, dtype: np.dtype, ndim: int, file_size: int
) -> _Header:
    if info.compress_type != zipfile.ZIP_STORED:
        raise UarmError(f"{member}: compressed members are not accepted", path)
    if info.file_size > file_size:
        raise UarmError(f"{member}: claims {info.file_size} bytes, more than the whole file", path)
    with archive.open(info) as handle:
        header = _read_header(path, member, handle)
        offset = handle.tell()
    if header.dtype.hasobject:
        raise UarmError(f"{member}: object arrays are refused (they would need pickle)", path)
    if header.dtype != dtype or len(header.shape) != ndim:
        raise UarmError(f"{member}: expected a {ndim}-d {dtype} array, found {len(header.shape)}-d {header.dtype}", path)
    if offset + header.data_bytes != info.file_size:
        raise UarmError(f"{member}: size does not match its shape {header.shape} (truncated?)", path)
    return header


def _read_header(path: Path, member: str, handle: Any) -> _Header:
    try:
        version = npy_format.read_magic(handle)
        if version == (1, 0):
            shape, fortran, dtype = npy_format.read_array_header_1_0(handle)
        elif version == (2, 0):
            shape, fortran, dtype = npy_format.read_array_header_2_0(handle)
        else:
            raise ValueError(f"npy version {version}")
    except (ValueError, EOFError, SyntaxError, TypeError, tokenize.TokenError, RecursionError, MemoryError) as exc:
        # numpy parses the header's Python literal itself; damaged bytes fail in many ways
        raise UarmError(f"{member}: not a valid .npy array ({type(exc).__name__}: {one_line(exc, 80)})", path) from None
    if fortran and len(shape) > 1:
        raise UarmError(f"{member}: Fortran-ordered arrays are not written by uarm-tui", path)
    if any(not isinstance(n, int) or n < 0 for n in shape):
        raise UarmError(f"{member}: invalid shape {shape}", path)
    return _Header(tuple(shape), dtype, math.prod(shape) * dtype.itemsize)


def _read_manifest(path: Path, archive: zipfile.ZipFile, file_size: int) -> dict[str, Any]:
    """The manifest member, header checked first: it names the kind, and so the other members."""
    name, (dtype, ndim) = MANIFEST_MEMBER
    info = next((i for i in archive.infolist() if i.filename == f"{name}.npy"), None)
    if info is None:
        raise UarmError(f"not a uarm-tui table (missing {name}.npy)", path)
    header = _check_member(path, archive, info, name, dtype, ndim, file_size)
    if header.data_bytes > MAX_MANIFEST_BYTES:
        raise UarmError(f"manifest too large ({header.data_bytes} bytes)", path)
    raw = _read_array(path, archive, name, dtype).tobytes()
    try:
        manifest = json.loads(raw.decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, ValueError, RecursionError):  # JSONDecodeError is a ValueError
        raise UarmError("manifest is not valid UTF-8 JSON", path) from None
    if not isinstance(manifest, dict):
        raise UarmError("manifest is not a JSON object", path)
    return manifest


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


_LEARN_RANGES = {f.name: f.metadata.get("range") for f in dataclasses.fields(LearnConfig)}
_Q_INIT_RANGE = _LEARN_RANGES["q_init"]
MAX_EPISODES = int(_LEARN_RANGES["max_episodes"].hi)  # no table has trained more episodes


def _check_manifest(path: Path, m: dict[str, Any], scene: SceneConfig | None) -> SceneConfig:
    """Format, version, required keys and the scene; returns the scene the table was made for."""
    if m.get("format") != FORMAT:
        raise UarmError(f"not a uarm-tui table (format {m.get('format')!r}, expected {FORMAT!r})", path)
    version = m.get("format_version")
    if version != FORMAT_VERSION:
        newer = isinstance(version, int) and not isinstance(version, bool) and version > FORMAT_VERSION
        hint = " (made by a newer uarm-tui; upgrade to read it)" if newer else ""
        raise UarmError(f"unsupported table format version {version!r}; this uarm-tui reads version {FORMAT_VERSION}{hint}", path)
    for key, kind in _REQUIRED.items():
        value = m.get(key)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise UarmError(f"manifest: {key} is missing or not a {getattr(kind, '__name__', kind)}", path)
    check_progress(path, m["progress"])
    check_number("seed", m["seed"], SEED_RANGE, True, f"{path}: manifest")
    if m["agent"] not in LEARNERS:
        raise UarmError(f"manifest: unknown agent {show_value(m['agent'])} (known: {', '.join(LEARNERS)})", path)
    for key, kind in (("history", list), ("optimum", dict)):
        if key in m and not isinstance(m[key], kind):
            raise UarmError(f"manifest: {key} is not a {kind.__name__}", path)
    csv = m.get("episode_csv")
    if csv is not None:
        digest = csv.get("sha256") if isinstance(csv, dict) else None
        if not (isinstance(digest, str) and len(digest) == 64 and set(digest) <= SHA256_HEX):
            raise UarmError("manifest: episode_csv.sha256 is missing or not a sha256 hex digest", path)
    made_for = scene_from_mapping(m["scene"], f"{path}: manifest")
    if made_for.digest() != m["scene_digest"]:
        raise UarmError("manifest: scene does not match its scene_digest (edited or damaged)", path)
    if scene is not None:
        require_scene(made_for, scene, path)
    return made_for


def check_progress(path: Path, progress: dict[str, Any]) -> None:
    """A manifest's ``progress``: every counter a non-negative integer, consistent with the episodes."""
    for key in PROGRESS_KEYS:
        if key not in progress:
            raise UarmError(f"manifest: progress.{key} is missing", path)
        value = progress[key]
        optional = key.startswith("first_")
        if not (optional and value is None) and (not isinstance(value, int) or isinstance(value, bool) or value < 0):
            raise UarmError(f"manifest: progress.{key} must be a non-negative integer", path)
    episodes = progress["episodes"]
    if episodes > MAX_EPISODES:
        raise UarmError(f"manifest: progress.episodes = {episodes} is more than any run can train ({MAX_EPISODES})", path)
    if progress["successes"] > episodes:
        raise UarmError(f"manifest: progress.successes ({progress['successes']}) exceeds the episodes ({episodes})", path)
    for key in ("first_success", "first_optimal"):
        if progress[key] is not None and not 1 <= progress[key] <= episodes:
            raise UarmError(f"manifest: progress.{key} = {progress[key]} is not one of the {episodes} episodes", path)


def require_scene(made_for: SceneConfig, scene: SceneConfig, path: Path, fix: str = "train a new table for this scene") -> None:
    """The one scene check of a table: ``made_for`` (its manifest's) must be ``scene``."""
    if made_for.digest() != scene.digest():
        raise UarmError(
            f"made for a different scene (table scene {made_for.digest()}, this scene {scene.digest()}); {fix}", path
        )


def _check_sizes(
    path: Path, m: dict[str, Any], h: dict[str, _Header], n_states: int, n_actions: int, kind: ValuesKind
) -> None:
    if (m["n_states"], m["n_actions"]) != (n_states, n_actions):
        raise UarmError(
            f"manifest says {m['n_states']} states x {m['n_actions']} actions, its scene has {n_states} x {n_actions}", path
        )
    problem = kind.check(m, {name: h[name].shape for name in kind.members}, n_states, n_actions)
    if problem is not None:
        raise UarmError(problem, path)


def _read_array(path: Path, archive: zipfile.ZipFile, member: str, dtype: np.dtype) -> np.ndarray:
    with archive.open(f"{member}.npy") as handle:
        array = npy_format.read_array(handle, allow_pickle=False)
    return np.ascontiguousarray(array, dtype=dtype)
