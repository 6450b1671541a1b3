"""Every loader, fed hostile bytes: the only outcome allowed is our one-line UarmError
(or, for a mutation that happens to keep the file valid, a normal load).

Hypothesis generates random bytes, truncations of valid files at any offset,
flipped bytes, and structural mutations (wrong types, huge numbers, deep nesting,
NaN and infinity) of tables (``load_table``), replays (``load_replay``), configs
(``load_scene``, ``load_learn``) and the episode CSVs a resume copies
(``copy_csv_rows``). Separate tests check that nothing is unpickled and that no
size claimed by a file is allocated before it is checked.
"""

from __future__ import annotations

import copy
import io
import json
import math
import os
import signal
import tracemalloc
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.lib import format as npy_format

from uarm_tui.errors import UarmError
from uarm_tui.learn.config import load_learn
from uarm_tui.learn.episode_log import CSV_HEADER, copy_csv_rows
from uarm_tui.learn.storage import load_table
from uarm_tui.replay.format import load_replay
from uarm_tui.sim.factory import load_scene

REPO = Path(__file__).resolve().parents[1]
TABLE = (REPO / "saved_tables" / "default.npz").read_bytes()
REPLAY = (REPO / "replays" / "default-test.jsonl").read_bytes()
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.fixture(autouse=True)
def liveness_guard():
    """A hang fails the test instead of stalling the suite (a bound, not a speed check)."""
    if not hasattr(signal, "SIGALRM"):
        yield
        return

    def hung(signum, frame):
        raise AssertionError("a loader hung")

    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(120)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture
def spot(tmp_path):
    """Write bytes to a fresh file and return its path."""
    counter = iter(range(10**9))

    def write(data: bytes, suffix: str) -> Path:
        p = tmp_path / f"f{next(counter)}{suffix}"
        p.write_bytes(data)
        return p

    return write


def only_our_error(load, path: Path) -> Any:
    try:
        return load(path)
    except UarmError as exc:
        message = str(exc)
        assert message and "\n" not in message, message
        assert str(path) in message, message  # names the file
        return None


# --- generators of hostile values ---------------------------------------------------------
WEIRD = st.one_of(
    st.none(), st.booleans(), st.integers(), st.sampled_from([2**63, -(2**63) - 1, 10**30, 10**400, 0, -1]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e308, -1e308, 5e-324]),
    st.text(max_size=30), st.just("x" * 5000), st.lists(st.integers(), max_size=5), st.just({}), st.just([]),
    st.just({"a": [1, {"b": None}]}),
)


def nested(depth: int) -> Any:
    v: Any = 0
    for i in range(depth):
        v = [v] if i % 2 else {"k": v}
    return v


def paths_of(obj: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += paths_of(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:4]):
            out += paths_of(v, prefix + (i,))
    return out


def mutate(obj: Any, data: st.DataObject) -> Any:
    """Replace, delete or add one value somewhere in a JSON-like tree."""
    obj = copy.deepcopy(obj)
    targets = [p for p in paths_of(obj) if p]
    path = data.draw(st.sampled_from(targets))
    parent = obj
    for k in path[:-1]:
        parent = parent[k]
    action = data.draw(st.sampled_from(["replace", "replace", "delete", "add", "nest"]))
    if action == "replace":
        parent[path[-1]] = data.draw(WEIRD)
    elif action == "nest":
        parent[path[-1]] = nested(data.draw(st.sampled_from([50, 500, 5000])))
    elif action == "delete":
        del parent[path[-1]]
    elif isinstance(parent, dict):
        parent[data.draw(st.text(min_size=1, max_size=10))] = data.draw(WEIRD)
    else:
        parent.append(data.draw(WEIRD))
    return obj


def dump(obj: Any) -> str:
    """JSON allowing NaN/Infinity, and deep nesting beyond the C encoder's recursion limit."""
    try:
        return json.dumps(obj)
    except (RecursionError, ValueError):
        return json.dumps("unencodable")


# --- tables -------------------------------------------------------------------------------
def _table_arrays() -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(TABLE), allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


ARRAYS = _table_arrays()
MANIFEST = json.loads(ARRAYS["manifest"].tobytes())


def npz(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def test_the_shipped_table_itself_loads():
    assert only_our_error(load_table, REPO / "saved_tables" / "default.npz") is not None


@FUZZ
@given(data=st.binary(max_size=3000))
def test_table_random_bytes(spot, data):
    assert only_our_error(load_table, spot(data, ".npz")) is None


@FUZZ
@given(cut=st.integers(0, len(TABLE) - 1))
def test_table_truncated_anywhere(spot, cut):
    assert only_our_error(load_table, spot(TABLE[:cut], ".npz")) is None


def test_table_truncated_at_every_512th_offset(spot):
    for cut in range(0, len(TABLE), 512):
        assert only_our_error(load_table, spot(TABLE[:cut], ".npz")) is None


@FUZZ
@given(flips=st.lists(st.tuples(st.integers(0, len(TABLE) - 1), st.integers(0, 255)), min_size=1, max_size=6))
def test_table_flipped_bytes(spot, flips):
    b = bytearray(TABLE)
    for i, v in flips:
        b[i] = v
    only_our_error(load_table, spot(bytes(b), ".npz"))  # a flip in the manifest's padding may keep it valid


@FUZZ
@given(data=st.data())
def test_table_manifest_mutations(spot, data):
    manifest = mutate(MANIFEST, data)
    arrays = dict(ARRAYS, manifest=np.frombuffer(dump(manifest).encode(), dtype=np.uint8))
    loaded = only_our_error(load_table, spot(npz(arrays), ".npz"))
    if loaded is not None:  # still valid: then it must be what it says
        assert loaded.manifest["format"] == "uarm-tui-qtable"
        assert len(loaded.values) == len(ARRAYS["states"])


@FUZZ
@given(
    member=st.sampled_from(["states", "values", "manifest"]),
    shape=st.one_of(st.tuples(st.integers(0, 2**62)), st.tuples(st.integers(0, 2**40), st.integers(0, 2**40)), st.just(())),
    dtype=st.sampled_from(["<i8", "<f8", "u1", ">f8", "<f4", "|O", "<U4", "V8", "<c16"]),
    fortran=st.booleans(),
)
def test_table_array_headers_claiming_anything(spot, member, shape, dtype, fortran):
    """A member whose .npy header lies about its shape or dtype (billions of rows, objects, ...)."""
    good = ARRAYS[member]
    header = {"descr": dtype, "fortran_order": fortran, "shape": shape}
    buf = io.BytesIO()
    npy_format.write_array_header_1_0(buf, header)
    buf.write(good.tobytes()[: 4096])
    blob = io.BytesIO()
    with zipfile.ZipFile(blob, "w", zipfile.ZIP_STORED) as z:
        for name in ARRAYS:
            if name == member:
                z.writestr(f"{name}.npy", buf.getvalue())
            else:
                b = io.BytesIO()
                npy_format.write_array(b, ARRAYS[name])
                z.writestr(f"{name}.npy", b.getvalue())
    tracemalloc.start()
    try:
        assert only_our_error(load_table, spot(blob.getvalue(), ".npz")) is None
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20, f"allocated {peak} bytes for a file of {len(blob.getvalue())}"


def test_a_manifest_claiming_billions_of_rows_is_refused_without_allocating(spot):
    for changes in ({"n_states": 10**12}, {"n_actions": 10**9}, {"progress": dict(MANIFEST["progress"], episodes=10**15)}):
        m = dict(MANIFEST, **changes)
        arrays = dict(ARRAYS, manifest=np.frombuffer(json.dumps(m).encode(), dtype=np.uint8))
        tracemalloc.start()
        try:
            assert only_our_error(load_table, spot(npz(arrays), ".npz")) is None
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        assert peak < 50 * 2**20, (changes, peak)


def test_object_arrays_are_refused_and_never_unpickled(spot, tmp_path):
    """A pickle inside an .npz or .npy that would create a file if it were ever unpickled."""
    evidence = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return (Path.touch, (evidence,))

    evil = np.array([Payload()], dtype=object)
    for member in ("states", "values", "manifest"):
        buf = io.BytesIO()
        np.savez(buf, **dict(ARRAYS, **{member: evil}))
        message = str(pytest.raises(UarmError, load_table, spot(buf.getvalue(), ".npz")).value)
        assert "object arrays are refused" in message
    bare = io.BytesIO()
    np.save(bare, evil, allow_pickle=True)  # a bare .npy, not even an archive
    pytest.raises(UarmError, load_table, spot(bare.getvalue(), ".npz"))
    pytest.raises(UarmError, load_table, spot(bare.getvalue(), ".npy"))
    assert not evidence.exists()


def test_nan_and_infinity_in_the_values_are_refused(spot):
    for bad in (math.nan, math.inf, -math.inf):
        values = ARRAYS["values"].copy()
        values[0, 0] = bad
        import hashlib

        m = dict(MANIFEST, checksum=hashlib.sha256(ARRAYS["states"].tobytes() + values.tobytes()).hexdigest())
        arrays = dict(ARRAYS, values=values, manifest=np.frombuffer(json.dumps(m).encode(), dtype=np.uint8))
        message = str(pytest.raises(UarmError, load_table, spot(npz(arrays), ".npz")).value)
        assert "NaN or infinity" in message


# --- replays ------------------------------------------------------------------------------
REPLAY_LINES = [json.loads(line) for line in REPLAY.decode().splitlines()]


@FUZZ
@given(data=st.binary(max_size=3000))
def test_replay_random_bytes(spot, data):
    assert only_our_error(load_replay, spot(data, ".jsonl")) is None


@FUZZ
@given(cut=st.integers(0, len(REPLAY) - 1))
def test_replay_truncated_anywhere(spot, cut):
    assert only_our_error(load_replay, spot(REPLAY[:cut], ".jsonl")) is None


def test_replay_truncated_at_every_offset(spot):
    for cut in range(0, len(REPLAY), 7):
        assert only_our_error(load_replay, spot(REPLAY[:cut], ".jsonl")) is None


@FUZZ
@given(data=st.data())
def test_replay_mutations(spot, data):
    lines = copy.deepcopy(REPLAY_LINES)
    i = data.draw(st.integers(0, len(lines) - 1))
    lines[i] = mutate(lines[i], data)
    text = "".join(dump(x) + "\n" for x in lines)
    only_our_error(load_replay, spot(text.encode(), ".jsonl"))


@FUZZ
@given(data=st.data())
def test_replay_line_surgery(spot, data):
    """Lines dropped, repeated, swapped or replaced by garbage."""
    lines = REPLAY.split(b"\n")[:-1]
    op = data.draw(st.sampled_from(["drop", "repeat", "swap", "garbage"]))
    i = data.draw(st.integers(0, len(lines) - 1))
    j = data.draw(st.integers(0, len(lines) - 1))
    if op == "drop":
        del lines[i]
    elif op == "repeat":
        lines.insert(i, lines[j])
    elif op == "swap":
        lines[i], lines[j] = lines[j], lines[i]
    else:
        lines[i] = data.draw(st.sampled_from([b"", b"{}", b"[]", b"null", b"NaN", b"[" * 100000, b'{"index": Infinity}', b"\xff\xfe"]))
    if lines == REPLAY.split(b"\n")[:-1]:
        return
    only_our_error(load_replay, spot(b"\n".join(lines) + b"\n", ".jsonl"))


# --- configs ------------------------------------------------------------------------------
def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return {math.inf: "inf", -math.inf: "-inf"}.get(v, "nan" if v != v else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    return '"?"'


SCENE_KEYS = ["step", "x_range", "y_range", "z_range", "start", "max_actions", "gripper", "object", "bin", "physics", "bogus"]
NESTED_KEYS = ["radius", "height", "x", "y", "mass", "half_width", "half_depth", "wall", "substep", "speed", "damping",
               "settle_steps", "rest_speed", "bogus"]
LEARN_KEYS = ["epsilon", "epsilon_decay", "discount", "learn_rate", "q_init", "max_episodes", "min_episodes", "bogus"]
TOML_VALUE = st.one_of(
    st.booleans(), st.integers(-(2**63), 2**63 - 1), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 5e-324, 1e-300, 0.0, 10**18]), st.text(max_size=10),
    st.lists(st.floats(-1, 1), max_size=4), st.lists(st.integers(-5, 5), max_size=4),
)


@st.composite
def config_text(draw) -> str:
    lines = []
    scene = draw(st.dictionaries(st.sampled_from(SCENE_KEYS), TOML_VALUE, max_size=4))
    if scene:
        lines += ["[scene]"] + [f"{k} = {toml_value(v)}" for k, v in scene.items()]
    for table in draw(st.lists(st.sampled_from(["gripper", "object", "bin", "physics"]), max_size=2, unique=True)):
        if table in scene:
            continue
        values = draw(st.dictionaries(st.sampled_from(NESTED_KEYS), TOML_VALUE, max_size=3))
        lines += [f"[scene.{table}]"] + [f"{k} = {toml_value(v)}" for k, v in values.items()]
    learn = draw(st.dictionaries(st.sampled_from(LEARN_KEYS), TOML_VALUE, max_size=4))
    if learn:
        lines += ["[learn]"] + [f"{k} = {toml_value(v)}" for k, v in learn.items()]
    return "\n".join(lines) + "\n"


@FUZZ
@given(text=config_text())
def test_config_structures(spot, text):
    p = spot(text.encode(), ".toml")
    only_our_error(load_scene, p)
    only_our_error(load_learn, p)


@FUZZ
@given(data=st.binary(max_size=2000))
def test_config_random_bytes(spot, data):
    p = spot(data, ".toml")
    only_our_error(load_scene, p)
    only_our_error(load_learn, p)


@pytest.mark.parametrize(
    "text",
    [
        "[scene]\nstep = 1" + "0" * 400 + "\n",
        "[scene.object]\nx = 1" + "0" * 400 + "\n",
        "[scene]\nstep = 5e-324\n",
        "[scene]\nstep = 1e-300\n",
        "[scene.bin]\nheight = 1e308\n",
        "[scene]\nx_range = [-1e308, 1e308]\n",
        "[learn]\nq_init = " + "9" * 5000 + "\n",
        "[learn]\nepsilon = " + "[" * 3000 + "]" * 3000 + "\n",
        "a = " + "{b = " * 2000 + "1" + "}" * 2000 + "\n",
        "[learn]\nepsilon = nan\n",
        "[scene.physics]\ndamping = inf\n",
        "[learn]\nepsilon = 1979-05-27T07:32:00Z\n",
    ],
)
def test_config_extremes(spot, text):
    p = spot(text.encode(), ".toml")
    assert only_our_error(load_scene, p) is None or only_our_error(load_learn, p) is None


# --- episode CSVs on resume ------------------------------------------------------------------
GOOD_CSV = CSV_HEADER + "".join(f"{k},{k % 2},{-1 - k % 3},{1 + k % 7},{k % 2},0.3,{1 + k % 8}\n" for k in range(1, 41))


def test_the_good_csv_is_copied():
    rows: list[str] = []
    assert copy_csv_rows(_write_tmp(GOOD_CSV.encode()), 40, rows.append) == 40


def _write_tmp(data: bytes) -> Path:
    import tempfile

    fd, name = tempfile.mkstemp(suffix=".episodes.csv")
    os.write(fd, data)
    os.close(fd)
    return Path(name)


@FUZZ
@given(data=st.binary(max_size=2000), upto=st.integers(0, 50))
def test_csv_random_bytes(spot, data, upto):
    only_our_error(lambda p: copy_csv_rows(p, upto, lambda line: None), spot(data, ".csv"))


@FUZZ
@given(cut=st.integers(0, len(GOOD_CSV) - 1), flips=st.lists(st.tuples(st.integers(0, len(GOOD_CSV) - 1), st.characters()), max_size=3))
def test_csv_truncated_and_damaged(spot, cut, flips):
    text = list(GOOD_CSV)
    for i, c in flips:
        text[i] = c
    data = "".join(text).encode("utf-8", "surrogatepass")[:cut]
    copied: list[str] = []
    n = only_our_error(lambda p: copy_csv_rows(p, 40, copied.append), spot(data, ".csv"))
    assert n is None or n == 40


def test_a_csv_with_one_gigantic_line_is_refused_without_reading_it_whole(spot):
    p = spot(CSV_HEADER.encode() + b"1" * (20 * 2**20) + b"\n", ".csv")
    tracemalloc.start()
    try:
        assert only_our_error(lambda q: copy_csv_rows(q, 1, lambda line: None), p) is None
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 2**20, peak
