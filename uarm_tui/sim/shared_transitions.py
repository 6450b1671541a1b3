"""Transitions simulated in one process, read by another without a copy or a pickle.

Actor-learners on one machine play the same scene: what one simulated, the others
need not simulate again. The buffer (a shared mapping the caller made, e.g. an
anonymous ``memfd``) holds a dense index, one int64 per (full state code, action),
then one append-only arena per writing process. An index slot is 0 (not known) or
1 + the byte offset of a record; only arena ``w``'s process writes arena ``w``, so
records never race, and two processes that set one slot set it to two records of
the same exact transition. A record names its pair and carries a CRC-32 of the
rest: a reader that sees a slot before the record's bytes (any CPU's store order)
finds the check wrong and simulates instead, so a read is either the exact
transition or nothing. One process's model also keeps the transitions past its
dictionary's limit in such a table of its own (``SceneModel.cache_limit``).
Only touched pages of a ``memfd`` are resident (the wide scene: a 26 MB index).
"""

from __future__ import annotations

import struct
import threading
import zlib
from typing import NamedTuple

from uarm_tui.sim.interface import MAX_PATH_POINTS, BinPose, Point

# crc32, body length, the pair it is of, next state code, rule number, path kind, path points, has object
_HEAD = struct.Struct("<IIqqBBBB4x")
_CRC, _CHECKED = struct.Struct("<I"), struct.Struct("<" + _HEAD.format[2:])  # the head's first field, and the rest (what the check covers)
_BIN = struct.Struct("<3d")
_POINT = struct.Struct("<3d")
_CURSOR = struct.Struct("<q")
ARENA_BYTES = 256 * 2**20  # one writer's arena (virtual; only written pages are resident)
MAX_RECORD = _HEAD.size + _BIN.size + _POINT.size * (1 + MAX_PATH_POINTS)

PATH_NONE, PATH_STRAIGHT, PATH_STORED = 0, 1, 2  # (), the contact-free move's (rebuilt), the points stored


class SharedRecord(NamedTuple):
    """What a record holds: enough for the model to rebuild the exact ``Transition``."""

    next_code: int
    rule: int
    path_kind: int
    path: tuple[Point, ...]
    object: Point | None
    bin: BinPose


def table_bytes(n_pairs: int, writers: int, arena_bytes: int = ARENA_BYTES) -> int:
    """The buffer's size for ``n_pairs`` (state, action) pairs and ``writers`` processes."""
    return 8 * n_pairs + writers * arena_bytes


class SharedTransitions:
    """A view of the shared buffer for writer ``writer`` of ``writers``.

    ``stored`` counts the records written here, ``taken`` the transitions read
    from it, ``duplicated`` the records written for a pair another process had
    written meanwhile (both simulated it), ``full`` whether this arena ran out."""

    def __init__(self, buffer: memoryview, n_pairs: int, writer: int, writers: int, arena_bytes: int = ARENA_BYTES) -> None:
        if not 0 <= writer < writers:
            raise ValueError(f"writer {writer} is outside [0, {writers})")
        if len(buffer) < table_bytes(n_pairs, writers, arena_bytes):
            raise ValueError(f"a shared transition table of {len(buffer):,} bytes is too small for {n_pairs:,} pairs")
        self._buf = buffer
        self._index = buffer[: 8 * n_pairs].cast("q")
        self.n_pairs = n_pairs
        start = 8 * n_pairs + writer * arena_bytes
        self._arena_start, self._arena_end = start, start + arena_bytes
        self._cursor = max(_CURSOR.unpack_from(buffer, start)[0], start + _CURSOR.size)  # a restarted writer appends
        self.stored = self.taken = self.duplicated = 0
        self.full = False
        self._lock = threading.Lock()

    def get(self, pair: int) -> SharedRecord | None:
        """The record of ``pair`` (state code * n_actions + action), if a whole one is there."""
        at = self._index[pair] - 1
        if at < 0:
            return None
        buf = self._buf
        crc, length, of, code, rule, kind, n_points, has_object = _HEAD.unpack_from(buf, at)
        body = at + _HEAD.size
        if of != pair or length > MAX_RECORD or n_points > MAX_PATH_POINTS or zlib.crc32(buf[at + 4 : body + length]) != crc:
            return None  # not all there yet (or never will be): the caller simulates
        bin_pose = _BIN.unpack_from(buf, body)
        body += _BIN.size
        obj = None
        if has_object:
            obj = _POINT.unpack_from(buf, body)
            body += _POINT.size
        path = tuple(_POINT.unpack_from(buf, body + k * _POINT.size) for k in range(n_points))
        self.taken += 1
        return SharedRecord(code, rule, kind, path, obj, bin_pose)

    def put(self, pair: int, record: SharedRecord) -> None:
        """Append ``record`` to this writer's arena and point ``pair`` at it."""
        if self.full:
            return
        stored_path = record.path if record.path_kind == PATH_STORED else ()
        body = _BIN.pack(*record.bin)
        if record.object is not None:
            body += _POINT.pack(*record.object)
        if stored_path:
            body += b"".join([_POINT.pack(*p) for p in stored_path])
        size = _HEAD.size + len(body)
        with self._lock:  # threads of one process (the dashboard's) share an arena's cursor
            at = self._cursor
            if at + size > self._arena_end:
                self.full = True
                return
            self._cursor = at + (size + 7) // 8 * 8
            _CURSOR.pack_into(self._buf, self._arena_start, self._cursor)
        checked = _CHECKED.pack(len(body), pair, record.next_code, record.rule, record.path_kind, len(stored_path),
                                int(record.object is not None)) + body  # every field after the check, and the body
        self._buf[at : at + size] = _CRC.pack(zlib.crc32(checked)) + checked
        if self._index[pair]:
            self.duplicated += 1
        self._index[pair] = at + 1
        self.stored += 1

    def release(self) -> None:
        """Let go of the views (the caller unmaps the buffer)."""
        self._index.release()
