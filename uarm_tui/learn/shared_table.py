"""A Q-table in memory that several processes read and write at once (actor-learners).

Dense (one float64 per state-action pair, one visited byte per state) but sparse
in practice: the memory is an anonymous ``memfd`` that the kernel fills on first
touch, so only the pages of visited rows are resident (the wide scene's 1.2 GiB
table holds some 25 MB). It has no name in ``/dev/shm``, so nothing is left behind
whatever kills the processes. Readers see an ordinary :class:`QTable` (kind
``"qtable"``, saved and loaded as one): only where its rows live differs.
"""

from __future__ import annotations

import array
import mmap
import os
from typing import Any

import numpy as np

from uarm_tui.errors import UarmError
from uarm_tui.learn.qtable import QTable

CONTROL_BYTES = 8  # [0]: the parent asks every actor-learner to stop
MAX_SHARED_BYTES = 64 * 2**30  # the virtual size of one shared table (only touched pages are resident)


def shared_bytes(n_states: int, n_actions: int) -> int:
    """The size of the shared segment: the values, one visited byte per state, a control byte."""
    return n_states * n_actions * 8 + n_states + CONTROL_BYTES


class SharedSegment:
    """An anonymous shared-memory file and its mapping; passed to another process
    as its file descriptor (``multiprocessing.reduction.send_handle``)."""

    def __init__(self, size: int, fd: int | None = None, what: str = "Q-table") -> None:
        if size > MAX_SHARED_BYTES:
            raise UarmError(
                f"a shared {what} of {size / 2**30:,.1f} GiB (virtual) is over the bound of "
                f"{MAX_SHARED_BYTES / 2**30:,.0f} GiB: use fewer states (a coarser scene) or actor_mode = \"rounds\""
            )
        self.size = size
        if fd is None:
            fd = os.memfd_create(f"uarm-tui-{what.replace(' ', '-')}", os.MFD_CLOEXEC)
            os.ftruncate(fd, size)
        self.fd = fd
        self.map = mmap.mmap(fd, size, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)

    @property
    def stop_requested(self) -> bool:
        """Has the parent asked every actor-learner to stop (before its next episode)? The
        segment's last CONTROL_BYTES are its control block."""
        return bool(self.map[self.size - CONTROL_BYTES])

    def request_stop(self, stop: bool = True) -> None:
        self.map[self.size - CONTROL_BYTES] = int(stop)

    def close(self) -> None:
        """Unmap and close (the kernel frees the memory once no process maps it)."""
        try:
            self.map.close()
        except BufferError:  # a view is still alive; the mapping goes with the process
            pass
        try:
            os.close(self.fd)
        except OSError:
            pass


class SharedRow(list):
    """A row as a plain list (reads at list speed), whose writes also go to the shared table."""

    __slots__ = ("_values", "_base")

    def __setitem__(self, i: Any, v: Any) -> None:
        list.__setitem__(self, i, v)
        self._values[self._base + i] = v


class SharedQTable(QTable):
    """A :class:`QTable` whose rows live in a :class:`SharedSegment`.

    ``row(obs)`` is a fresh copy of the shared row whose writes go through (another
    process's updates between two reads are seen at the next read: Hogwild's
    lock-free updates). ``visited`` is what this process knows: the rows it created,
    and those :meth:`note_visited` was told of (the run's parent hears of every one).
    """

    def __init__(self, n_states: int, n_actions: int, q_init: float, segment: SharedSegment) -> None:
        super().__init__(n_states, n_actions, q_init)
        self.segment = segment
        buf = memoryview(segment.map)
        cells = n_states * n_actions
        self._values = buf[: cells * 8].cast("d")
        self._seen = buf[cells * 8 : cells * 8 + n_states]
        self._mine: set[int] = set()  # rows this process knows to exist
        self.created: list[int] = []  # rows this process created since the last take_created()

    @classmethod
    def create(cls, table: QTable) -> "SharedQTable":
        """A new shared table holding ``table``'s rows (a resumed run's)."""
        shared = cls(table.n_states, table.n_actions, table.q_init, SharedSegment(shared_bytes(table.n_states, table.n_actions)))
        for s, row in table.rows.items():
            shared._write_row(s, row)
        return shared

    def _write_row(self, obs: int, row: list[float]) -> None:
        base = obs * self.n_actions
        self._values[base : base + self.n_actions] = array.array("d", row)
        self._seen[obs] = 1
        self._mine.add(obs)

    def __len__(self) -> int:
        return len(self._mine)

    @property  # type: ignore[override]
    def rows(self) -> dict[int, list[float]]:
        """A snapshot of the known rows (for the readers that want a dict)."""
        return {s: self._read(s) for s in sorted(self._mine)}

    @rows.setter
    def rows(self, value: dict[int, list[float]]) -> None:  # QTable.__init__ sets an empty dict
        if value:
            raise TypeError("a shared table's rows are written through row()")

    def _read(self, obs: int) -> list[float]:
        base = obs * self.n_actions
        return list(self._values[base : base + self.n_actions])

    def _exists(self, obs: int) -> bool:
        if obs in self._mine:
            return True
        if self._seen[obs]:
            self._mine.add(obs)
            return True
        return False

    # --- for the learners ------------------------------------------------------------
    def _ensure(self, obs: int) -> None:
        """Create the row of ``obs`` at q_init on first visit (noted for the parent)."""
        if not self._exists(obs):
            self._write_row(obs, [self.q_init] * self.n_actions)
            self.created.append(obs)

    def row(self, obs: int) -> list[float]:
        self._ensure(obs)
        base = obs * self.n_actions
        r = SharedRow(self._values[base : base + self.n_actions])
        r._values = self._values
        r._base = base
        return r

    def move_towards(self, obs: int, action: int, target: float, rate: float) -> tuple[float, float]:
        """The one cell, read and written in place (not the whole row copied out: a step's update
        touches one value of 62)."""
        self._ensure(obs)
        i = obs * self.n_actions + action
        old = self._values[i]
        self._values[i] = new = old + rate * (target - old)
        return old, new

    def values(self, obs: int) -> list[float]:
        return self._read(obs) if self._exists(obs) else [self.q_init] * self.n_actions

    def best_value(self, obs: int) -> float:
        if not self._exists(obs):
            return self.q_init
        base = obs * self.n_actions
        return max(self._values[base : base + self.n_actions])

    def greedy(self, obs: int) -> int:
        if not self._exists(obs):
            return 0
        r = self._read(obs)
        return r.index(max(r))

    def visited(self) -> list[int]:
        return sorted(self._mine)

    def has_values(self, obs: int) -> bool:
        return self._exists(obs)

    def note_visited(self, states: list[int]) -> None:
        """Rows another process created (its reports to the parent)."""
        self._mine.update(states)

    def take_created(self) -> list[int]:
        out, self.created = self.created, []
        return out

    def to_arrays(self) -> dict[str, np.ndarray]:
        states = np.array(self.visited(), dtype="<i8")
        grid = np.frombuffer(self.segment.map, dtype="<f8", count=self.n_states * self.n_actions).reshape(-1, self.n_actions)
        return {"states": states, "values": np.array(grid[states], dtype="<f8").reshape(len(states), self.n_actions)}

    def published(self, changed: "set[int] | None") -> dict[int, list[float]]:
        keys = self._mine if changed is None else changed
        return {s: self._read(s) for s in keys if self._exists(s)}

    def receive(self, payload: dict[int, list[float]]) -> None:
        for s, row in payload.items():
            self._write_row(s, row)

    def release(self) -> None:
        """Let go of the segment (after :meth:`copy`: this table is unusable then)."""
        self._values.release()
        self._seen.release()
        self.segment.close()

    def copy(self) -> QTable:
        """A plain in-process table with the rows known here (what outlives the segment)."""
        t = QTable(self.n_states, self.n_actions, self.q_init)
        t.rows = self.rows
        return t

    def __eq__(self, other: object) -> bool:
        return isinstance(other, QTable) and self.rows == other.rows and self.n_actions == other.n_actions

    __hash__ = None  # type: ignore[assignment]
