"""A race's per-episode curves, one small ``.npz`` per run, so that a race resumed
after Ctrl-C can draw the figures of the runs it did not run this time.

``compare`` saves a run's curves (atomically) *before* its row is appended to
``compare.csv``, so a row in the file means its curves are on disk; a row whose
curves are missing is dropped and its run redone. Files are loaded with
``allow_pickle=False`` and checked (arrays, types, one length) before use.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, Mapping

from uarm_tui.atomic import write_bytes_atomic
from uarm_tui.errors import UarmError

CURVES_DIR = "curves"
SERIES = ("success", "reward", "actions", "explorations")


def curves_path(directory: Path, key: str) -> Path:
    return directory / f"{key}.npz"


def save_curves(directory: Path, key: str, curves: Mapping[str, Any]) -> Path:
    import numpy as np

    arrays = {
        "first": np.asarray([int(curves["first"])], dtype=np.int64),
        "success": np.asarray(curves["success"], dtype=bool),
        "reward": np.asarray(curves["reward"], dtype=np.float64),
        "actions": np.asarray(curves["actions"], dtype=np.int64),
        "explorations": np.asarray(curves["explorations"], dtype=np.int64),
    }
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return write_bytes_atomic(curves_path(directory, key), buffer.getvalue())


def load_curves(directory: Path, key: str) -> dict[str, Any]:
    """A run's curves as lists, as the run returned them; a damaged file is one line naming it."""
    import numpy as np

    path = curves_path(directory, key)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in ("first", *SERIES)}
    except (OSError, KeyError, ValueError) as exc:
        raise UarmError(f"not a race's curves file ({' '.join(str(exc).split())[:120]}); "
                        "delete it to redo its run, or rerun with --force", path) from None
    lengths = {len(arrays[name]) for name in SERIES}
    if len(arrays["first"]) != 1 or len(lengths) != 1 or any(arrays[n].ndim != 1 for n in SERIES):
        raise UarmError("not a race's curves file (its series differ in length); delete it to redo its run", path)
    kinds = {"success": "b", "reward": "f", "actions": "i", "explorations": "i"}
    if any(arrays[n].dtype.kind != k for n, k in kinds.items()):
        raise UarmError("not a race's curves file (a series of the wrong type); delete it to redo its run", path)
    return {"first": int(arrays["first"][0]), **{n: arrays[n].tolist() for n in SERIES}}
