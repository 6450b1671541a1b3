"""Q* computed in a process of its own, its answer sent back as ``.npz`` bytes (no pickle).

Why a process (issue 32): value iteration over the exact model is CPU-bound
Python and physics (the default scene: 36,518 pairs, 15 to 25 s beside
training). On a thread it shared the GIL with the training worker for all that
time, which with ``dqn`` is most of a run to its stopping rule: the dashboard
trained at about 0.4 of headless speed meanwhile (``bench/bench_ui.py --agent
dqn --qstar``). In a process it only shares the machine's cores.

The process is started with ``spawn`` (never the fork server the dashboard's
actors use: its preloaded modules are theirs to choose), dies with its parent,
and is ended at once by :meth:`QStarProcess.stop` (quitting), so quitting never
waits for it.
"""

from __future__ import annotations

import io
import multiprocessing
import threading
from typing import Any

import numpy as np

from uarm_tui.learn.qstar import QStar

ERROR = b"E"  # an answer that starts so is a one-line error, not a result
HEADROOM = 1 << 16  # bytes of .npz headers and members beside the two arrays
NICE = 10  # the process's niceness above the dashboard's: training first where both want a core


class Stopped(Exception):
    """The computation was stopped before it answered (the dashboard is quitting)."""


def answer_bytes(qstar: QStar) -> bytes:
    """Q* as ``.npz`` bytes: the state codes in row order, the values, start and sweeps."""
    buffer = io.BytesIO()
    keys = np.fromiter(qstar.index, dtype=np.int64, count=len(qstar.index))
    np.savez(
        buffer, keys=keys, q=qstar.q, counts=np.array([qstar.start, qstar.sweeps], dtype=np.int64),
        discount=np.array([qstar.discount], dtype=np.float64),
    )
    return buffer.getvalue()


def max_answer_bytes(states: int, n_actions: int) -> int:
    """The largest answer for a scene of ``states`` state codes and ``n_actions`` actions."""
    return states * 8 * (1 + n_actions) + HEADROOM


def from_answer(data: bytes, states: int, n_actions: int) -> QStar:
    """The Q* of :func:`answer_bytes`, checked against the scene's sizes."""
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        keys, q, counts, discount = npz["keys"], npz["q"], npz["counts"], npz["discount"]
    rows = keys.shape[0] if keys.ndim == 1 else -1
    if not (0 < rows <= states and q.shape == (rows, n_actions) and counts.shape == (2,) and discount.shape == (1,)):
        raise ValueError(f"an answer of the wrong shape (keys {keys.shape}, q {q.shape}, counts {counts.shape})")
    index = {int(k): i for i, k in enumerate(keys.tolist())}
    start = int(counts[0])
    if len(index) != rows or index.get(start) != 0:
        raise ValueError("an answer whose states repeat, or whose first state is not its start")
    return QStar(float(discount[0]), start, index, np.array(q, dtype=np.float64), int(counts[1]))


def _compute(conn: Any, scene: Any, discount: float) -> None:
    """The process's whole life: compute Q* of ``scene``, send it back, end."""
    from uarm_tui.hosting.lifeline import die_with_parent

    die_with_parent()
    try:
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the dashboard's
        from uarm_tui.sim.factory import PickPlaceEnv

        data = answer_bytes(QStar.compute(PickPlaceEnv(scene), discount))
    except Exception as exc:  # said in the chart's note; the dashboard goes on
        from uarm_tui.settings import one_line

        data = ERROR + one_line(exc).encode("utf-8", "replace")
    conn.send_bytes(data)
    conn.close()


def _be_nice(pid: int) -> None:
    """Lower the process's priority from its first instant (its imports included): it gets
    the cores training leaves, so on a busy machine training goes first."""
    import os

    try:
        os.setpriority(os.PRIO_PROCESS, pid, min(19, os.getpriority(os.PRIO_PROCESS, 0) + NICE))
    except (AttributeError, OSError):  # not on this platform, or not allowed: it runs at the dashboard's
        pass


class QStarProcess:
    """One computation of Q* in a process; :meth:`result` blocks (call it from a worker
    thread: waiting on the pipe holds no GIL), :meth:`stop` ends it from any thread."""

    def __init__(self, scene: Any, discount: float, states: int, n_actions: int) -> None:
        self.states, self.n_actions = int(states), int(n_actions)
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_compute, args=(child, scene, float(discount)), name="uarm-tui Q*", daemon=True)
        self._stopped = threading.Event()
        self._proc.start()
        child.close()
        _be_nice(self._proc.pid)

    def result(self) -> QStar:
        """Q*, once the process sends it; raises :class:`Stopped` after :meth:`stop`,
        ``RuntimeError`` for the process's own error or an answer refused."""
        limit = max_answer_bytes(self.states, self.n_actions)
        try:
            data = self._conn.recv_bytes(limit)
        except EOFError:
            if self._stopped.is_set():
                raise Stopped from None
            raise RuntimeError(f"its process ended without an answer (exit code {self._proc.exitcode})") from None
        except OSError:  # longer than limit: never read
            self.stop()
            raise RuntimeError(f"its process's answer is longer than {limit:,} bytes, the most this scene allows") from None
        finally:
            self._conn.close()
            self._proc.join(timeout=5)
        if data.startswith(ERROR):
            raise RuntimeError(data[len(ERROR):].decode("utf-8", "replace"))
        try:
            return from_answer(data, self.states, self.n_actions)
        except (ValueError, KeyError, OSError) as exc:
            raise RuntimeError(f"its process's answer was refused: {exc}") from None

    def stop(self) -> None:
        """End the process now (its answer, if any, is dropped)."""
        self._stopped.set()
        if self._proc.is_alive():
            self._proc.kill()
