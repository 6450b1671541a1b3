"""The replay file: JSON Lines, version 1 (documented in docs/replays.md).

Line 1 is a header object: format name and version, package version, the whole
scene and learning configuration, seed, episode, agent, table checksum, tag,
creation time and the outcome. Each further line is one action of the episode
with every :class:`~uarm_tui.learn.episode.StepRecord` field (plus the
gripper's height level). Plain JSON keeps replays readable by any tool; floats
are written with ``repr`` so they load back bit for bit.

Loading is bounded (file and line sizes are checked before parsing), never
unpickles, and validates every field against the recorded scene, so a truncated,
corrupt, hand-edited or future-version file is refused with
``FILE: line N: problem`` instead of being half-loaded.
"""

from __future__ import annotations

import dataclasses
import datetime
import io
import json
import os
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

from uarm_tui import __version__
from uarm_tui.atomic import check_regular_file, describe_os_error, is_temporary, prepare_atomic
from uarm_tui.errors import UarmError
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import EpisodeResult, StepRecord, episode_seed
from uarm_tui.bounded_read import LineTooLong, TooLarge, capped_lines
from uarm_tui.replay.checks import line_error
from uarm_tui.replay.schema import HUMAN, FORMAT, MAX_FILE_BYTES, MAX_LINE_BYTES, SUFFIX, TAGS, VERSION
from uarm_tui.replay.validate import check_header, check_outcome, check_step
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import Lattice
from uarm_tui.sim.interface import RULE_BY_NUMBER, LayoutInfo

__all__ = [
    "FORMAT", "MAX_FILE_BYTES", "MAX_LINE_BYTES", "SUFFIX", "TAGS", "VERSION", "Replay", "ReplayExistsError",
    "encode_replay", "load_replay", "make_header", "parse_replay", "save_replay", "step_to_json",
]  # fmt: skip


class ReplayExistsError(UarmError):
    """Saving would replace an existing replay; nothing is ever overwritten silently."""


@dataclasses.dataclass(frozen=True)
class Replay:
    """A validated replay: its header (as read), its steps and the configs it was made with."""

    header: dict[str, Any]
    steps: tuple[StepRecord, ...]
    path: Path
    scene: SceneConfig
    learn: LearnConfig

    @property
    def outcome(self) -> dict[str, Any]:
        return self.header["outcome"]


# --- writing -----------------------------------------------------------------------
def now_iso() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def make_header(
    result: EpisodeResult,
    *,
    scene: SceneConfig,
    learn: LearnConfig,
    seed: int,
    agent: str,
    tag: str,
    episode: int,
    table_checksum: str | None = None,
    created: str | None = None,
    rng: str | None = None,
) -> dict[str, Any]:
    """The header line for a recorded episode. ``episode`` is the training episode
    (for a greedy test, ``result.greedy``: how many training episodes the table had seen).
    ``rng`` is the seed string of the episode's ``random.Random`` (default: the
    trainer's ``episode_seed(seed, result.episode)``; none for a greedy episode)."""
    greedy = result.greedy
    drawn = not greedy and agent != HUMAN  # a person's choices draw nothing
    if rng is None and drawn:
        rng = episode_seed(seed, result.episode)
    return {
        "format": FORMAT,
        "version": VERSION,
        "package_version": __version__,
        "created": created or now_iso(),
        "tag": tag,
        "agent": agent,
        "seed": int(seed),
        "episode": int(episode),
        "greedy": greedy,
        "epsilon": float(result.epsilon),
        "rng": rng if drawn else None,
        "table_checksum": table_checksum,
        "outcome": {
            "success": bool(result.success),
            "return": float(result.reward),
            "actions": int(result.actions),
            "explorations": int(result.explorations),
            "truncated": bool(result.truncated),
            "rule": int(result.rule),
            "rule_name": RULE_BY_NUMBER[result.rule].name if result.rule in RULE_BY_NUMBER else "",
        },
        "scene_digest": scene.digest(),
        "scene": scene.to_dict(),
        "learn": learn.to_dict(),
        **({"layout": int(result.layout)} if scene.layout.random else {}),
        **({"layout_at": layout_at(result.layout_info)} if scene.layout.random and result.layout_info else {}),
        **({"start": [int(i) for i in result.start]} if getattr(result, "start", None) is not None else {}),
        **({"actor": int(result.actor)} if getattr(result, "actor", None) is not None else {}),
    }


def layout_at(info: LayoutInfo) -> dict[str, list[float]]:
    """The header's ``layout_at``: where the start layout puts the object and the bin
    (so that drawing a replay needs no simulator to find them)."""
    return {"object": [float(v) for v in info["object"]], "bin": [float(v) for v in info["bin"]]}


def step_to_json(rec: StepRecord, lattice: Lattice) -> dict[str, Any]:
    return {
        "index": rec.index,
        "action": rec.action,
        "label": rec.label,
        "explored": rec.explored,
        "reward": rec.reward,
        "rule": rec.rule,
        "rule_name": rec.rule_name,
        "obs": rec.obs,
        "next_obs": rec.next_obs,
        "q_values": list(rec.q_values),
        "gripper": list(rec.gripper),
        "gripper_level": lattice.index_of(rec.gripper[2], 2),
        "engaged": rec.engaged,
        "holding": rec.holding,
        "object": None if rec.object is None else list(rec.object),
        "object_status": rec.object_status,
        "bin": list(rec.bin),
        "path": [list(p) for p in rec.path],
    }


def _dump(obj: Any) -> str:
    # repr-exact floats; NaN/infinity would not be JSON, so refuse them
    return json.dumps(obj, separators=(",", ":"), allow_nan=False) + "\n"


def encode_replay(header: dict[str, Any], steps: Sequence[StepRecord], path: Path | None = None) -> bytes:
    """The file's bytes; the header is checked first (its scene gives the lattice)."""
    where = path or Path("replay")
    try:
        head = _dump(header)
        lattice = check_header(json.loads(head), where).lattice
        lines = [head] + [_dump(step_to_json(s, lattice)) for s in steps]
    except ValueError as exc:  # NaN or infinity somewhere
        raise UarmError(f"cannot save replay: {exc}", path) from None
    return "".join(lines).encode("utf-8")


def save_replay(path: str | Path, header: dict[str, Any], steps: Sequence[StepRecord], *, overwrite: bool = False) -> Path:
    """Write a replay atomically; refuse to replace an existing file unless ``overwrite``.

    The encoded bytes are validated by the loader first, so a replay that
    :func:`load_replay` would refuse is never written."""
    path = Path(path)
    data = encode_replay(header, steps, path)
    parse_replay(_split(data), path)
    if path.is_dir():
        raise UarmError("is a directory, not a replay file", path)
    if not overwrite and os.path.lexists(path):
        raise ReplayExistsError("already exists; not overwriting a replay", path)
    prepared = prepare_atomic(path, lambda h: h.write(data))
    if overwrite:
        return prepared.commit()
    # commit_new hard-links the complete file into place: it fails if the name
    # was taken meanwhile (even by another process), so nothing is replaced.
    if prepared.commit_new([path]) is None:
        raise ReplayExistsError("already exists; not overwriting a replay", path)
    return path


# --- reading -----------------------------------------------------------------------
def load_replay(path: str | Path) -> Replay:
    """Read and validate a replay file; any problem is a one-line UarmError."""
    p = Path(path)
    if is_temporary(p):
        raise UarmError("is the temporary file of an interrupted write, not a replay", p)
    st = check_regular_file(p, "replay file")
    if st.st_size > MAX_FILE_BYTES:
        raise UarmError(f"too large for a replay ({st.st_size} bytes; at most {MAX_FILE_BYTES})", p)
    try:
        with open(p, "rb") as handle:
            return parse_replay(_read_lines(handle, p), p)
    except OSError as exc:
        raise UarmError(describe_os_error(exc), p) from None


def _read_lines(handle: Any, path: Path) -> Iterator[tuple[int, bytes]]:
    """Numbered lines, each read with a length limit (no unbounded reads)."""
    try:
        yield from capped_lines(handle, MAX_LINE_BYTES, MAX_FILE_BYTES)
    except LineTooLong as exc:
        raise line_error(path, exc.number, f"longer than {MAX_LINE_BYTES} bytes; not a replay line") from None
    except TooLarge:
        raise UarmError(f"too large for a replay (over {MAX_FILE_BYTES} bytes)", path) from None


def _split(data: bytes) -> Iterator[tuple[int, bytes]]:
    """In-memory bytes split exactly as a file is read (on ``\n`` only)."""
    return _read_lines(io.BytesIO(data), Path("replay"))


def parse_replay(lines: Iterable[tuple[int, bytes]], path: Path) -> Replay:
    """Validate numbered raw lines as a replay (the loader's core, also run before saving)."""
    it = iter(lines)
    first = next(it, None)
    if first is None:
        raise line_error(path, 1, "empty file, not a uarm-tui replay")
    ctx = check_header(_decode(first[1], first[0], path, header=True), path)
    expected = ctx.header["outcome"]["actions"]
    steps: list[StepRecord] = []
    last_line = 1
    for n, raw in it:
        last_line = n
        if len(steps) == expected:
            raise line_error(path, n, f"more steps than the header's {expected} actions")
        obj = _decode(raw, n, path, header=False)
        steps.append(check_step(obj, n, path, ctx, steps[-1] if steps else None))
    if len(steps) < expected:
        raise line_error(
            path, last_line + 1, f"truncated: the header says {expected} actions but the file ends after {len(steps)} steps"
        )
    check_outcome(ctx, steps, path)
    return Replay(ctx.header, tuple(steps), path, ctx.scene, ctx.learn)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number JSON allows")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate field {k!r}")
        out[k] = v
    return out


def _decode(raw: bytes, n: int, path: Path, header: bool) -> Any:
    complete = raw.endswith(b"\n")
    cut = "truncated: the last line is incomplete (the file was cut off)"
    not_replay = "not a uarm-tui replay"
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        if header:
            raise line_error(path, n, f"{not_replay} (binary data, not UTF-8 text)") from None
        raise line_error(path, n, cut if not complete else "not UTF-8 text") from None
    if not text.strip():
        raise line_error(path, n, f"{not_replay} (line 1 is blank)" if header else "blank line")
    try:
        obj = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except RecursionError:
        raise line_error(path, n, "corrupt JSON: nested too deeply") from None
    except ValueError as exc:
        if header and FORMAT not in text:
            raise line_error(path, n, f"{not_replay} (not JSON Lines)") from None
        if not complete:
            raise line_error(path, n, cut) from None
        msg = exc.msg if isinstance(exc, json.JSONDecodeError) else str(exc)
        where = f" at column {exc.colno}" if isinstance(exc, json.JSONDecodeError) else ""
        raise line_error(path, n, f"corrupt JSON: {msg}{where}") from None
    if header:
        if not isinstance(obj, dict) or "format" not in obj:
            raise line_error(path, n, f"{not_replay} (line 1 is not a replay header)")
        if obj["format"] != FORMAT:
            raise line_error(path, n, f"{not_replay} (format is {str(obj['format'])[:60]!r}, expected {FORMAT!r})")
    if not complete:
        raise line_error(path, n, "truncated: no newline at the end of the file (the file was cut off?)")
    return obj


