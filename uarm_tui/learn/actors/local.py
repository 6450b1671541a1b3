"""Actors as local processes, one pipe each; a lost process is started again.

Each process ignores SIGINT (the learner decides what a Ctrl-C means: finish the
round, save, exit) and dies with the learner (``PR_SET_PDEATHSIG``). The
learner pickles a publication once for every actor. A process that dies (killed,
out of memory) is started again from the values the learner last published
(:class:`~uarm_tui.learn.actors.driver.ActorDriver` keeps that copy) and what
its own copy held beyond them (:class:`~uarm_tui.learn.actors.messages.Restore`),
and given its request again: nothing the learner has applied is lost, and in rounds the
replayed request gives the same episodes.
"""

from __future__ import annotations

import dataclasses
import pickle
import signal
from typing import Any, Callable

from uarm_tui.errors import UarmError
from uarm_tui.learn.actors.messages import ActorSpec, Assignment, Batch, Restore
from uarm_tui.settings import one_line

ACTOR_PRELOAD = ["uarm_tui.sweep.forkserver_lifeline", "uarm_tui.learn.actors.actor", "uarm_tui.sim.factory"]
MAX_RESTARTS = 10  # restarts of one actor in one run before the run gives up
READY_SECONDS = 120.0  # an actor that has not started by then is not going to


def _serve(conn: Any, spec: ActorSpec, values: Any, restore: Restore | None = None) -> None:
    """A process's whole life: build the actor, then answer requests until told to stop."""
    from uarm_tui.learn.actors.actor import Actor
    from uarm_tui.sweep.lifeline import die_with_parent

    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    actor = Actor(spec, values, restore)
    conn.send_bytes(b"ready")
    while True:
        try:
            data = conn.recv_bytes()
        except EOFError:
            return
        if not data:
            return
        conn.send_bytes(answer(actor, data))


def answer(actor: Any, data: bytes) -> bytes:
    """An actor's reply to a request made by :func:`request`: its pickled :class:`Batch`
    (the same for every host: a local process, a Ray actor), or :class:`ActorFailed`."""
    published, assignments = pickle.loads(data)
    publication = pickle.loads(published) if published else None
    try:
        reply: Any = actor.serve(publication, assignments)
    except Exception as exc:  # a bug, not a loss: say it once, do not start the actor again
        reply = ActorFailed(actor.index, f"{type(exc).__name__}: {exc}")
    return pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)


@dataclasses.dataclass(frozen=True)
class ActorFailed:
    """An actor's reply when playing raised: the learner stops the run with it, in one line."""

    actor: int
    problem: str

    def error(self) -> UarmError:
        return UarmError(f"actor {self.actor} failed: {one_line(self.problem)}")


class ActorLost(UarmError):
    """An actor could not be started again (``MAX_RESTARTS``), or not at all: the run stops, in one line."""


class ActorHost:
    """What every host of actors (local processes, Ray actors) keeps per actor and does
    the same way: each actor's request in flight (resent after a loss), its
    :class:`Restore` (what a restart needs beyond ``full()``, taken from its replies),
    the losses counted against :data:`MAX_RESTARTS`, and the reading of a reply."""

    where = ""

    def __init__(self, specs: list[ActorSpec], full: Callable[[], Any]) -> None:
        self.specs = specs
        self.full = full
        self.n = len(specs)
        self.restarts = 0
        self._restarts = [0] * self.n
        self._last: list[bytes | None] = [None] * self.n
        self._restore = [Restore() for _ in range(self.n)]

    def _count_loss(self, i: int) -> None:
        """Count a loss of actor ``i``: past MAX_RESTARTS the run stops, in one line."""
        self._restarts[i] += 1
        self.restarts += 1
        if self._restarts[i] > MAX_RESTARTS:
            raise ActorLost(f"actor {i} was lost {self._restarts[i]} times")

    def _reply(self, i: int, data: bytes) -> Batch:
        """Actor ``i``'s pickled reply (our own actor's, see :func:`answer`) as a Batch."""
        batch = pickle.loads(data)
        self._last[i] = None
        if isinstance(batch, ActorFailed):
            raise batch.error()
        self._restore[i].take(batch)
        return batch


class LocalActors(ActorHost):
    """N actor processes. ``submit(i, publication, assignments)`` sends a request;
    ``collect(i)`` waits for its :class:`Batch`; ``ready()`` lists actors whose
    reply is waiting. ``full()`` gives the values a restarted actor starts from."""

    where = "local processes"

    def __init__(self, specs: list[ActorSpec], full: Callable[[], Any]) -> None:
        from uarm_tui.subprocesses import worker_context

        # a network's actors fork from a server that has imported torch already (2 s each otherwise)
        torch = ["uarm_tui.learn.function_values", "torch"] if specs and specs[0].agent == "dqn" else []
        self._ctx = worker_context(ACTOR_PRELOAD + torch)
        super().__init__(specs, full)
        self._procs: list[Any] = [None] * self.n
        self._conns: list[Any] = [None] * self.n
        values = full()
        for i in range(self.n):
            self._start(i, values)
        for i in range(self.n):
            self._await_ready(i)

    def _start(self, i: int, values: Any, restore: Restore | None = None) -> None:
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(target=_serve, args=(child, self.specs[i], values, restore), name=f"uarm-tui actor {i}", daemon=True)
        proc.start()
        child.close()
        self._procs[i], self._conns[i] = proc, parent

    def _await_ready(self, i: int) -> None:
        """Wait for actor ``i`` to start; one that dies while starting is started again
        (counted against MAX_RESTARTS, as any loss)."""
        while True:
            conn = self._conns[i]
            try:
                if not conn.poll(READY_SECONDS) or conn.recv_bytes() != b"ready":
                    raise ActorLost(f"actor {i} did not start")
                return
            except (EOFError, OSError):
                self._count_loss(i)
                self._respawn(i)

    def _restart(self, i: int) -> None:
        self._count_loss(i)
        self._respawn(i)
        self._await_ready(i)

    def _respawn(self, i: int) -> None:
        """End actor ``i``'s process, if it lives, and start it again from the values it would hold now."""
        old = self._procs[i]
        if old.is_alive():
            old.kill()
        old.join(5)
        self._conns[i].close()
        self._start(i, self.full(), self._restore[i])

    def submit(self, i: int, request: bytes) -> None:
        """Send actor ``i`` a request made by :func:`request` (pickled once for all)."""
        self._last[i] = request
        try:
            self._conns[i].send_bytes(request)
        except (BrokenPipeError, ConnectionResetError, OSError):
            self._recover(i)

    def _recover(self, i: int) -> None:
        while True:
            self._restart(i)
            try:
                self._conns[i].send_bytes(self._last[i])
                return
            except (BrokenPipeError, ConnectionResetError, OSError):
                continue

    def ready(self, timeout: float) -> list[int]:
        """Actors whose reply (or loss) is waiting, after at most ``timeout`` seconds."""
        from multiprocessing.connection import wait

        by_conn = {id(c): i for i, c in enumerate(self._conns) if self._last[i] is not None}
        waiting = [self._conns[i] for i in by_conn.values()]
        return sorted(by_conn[id(c)] for c in wait(waiting, timeout))

    def collect(self, i: int) -> Batch:
        """Actor ``i``'s reply to its request (started again and asked again if lost)."""
        while True:
            try:
                data = self._conns[i].recv_bytes()
            except (EOFError, ConnectionResetError, OSError):
                self._recover(i)
                continue
            return self._reply(i, data)

    def pids(self) -> list[int]:
        return [p.pid for p in self._procs]

    def close(self) -> None:
        for conn in self._conns:
            try:
                conn.send_bytes(b"")
            except OSError:
                pass
        for proc in self._procs:
            proc.join(2)
            if proc.is_alive():
                proc.kill()
                proc.join(2)
        for conn in self._conns:
            conn.close()


def request(publication: bytes, assignments: list[Assignment]) -> bytes:
    """A request: a pickled :class:`Publication` (the same bytes for every actor of a
    round) and the actor's own assignments."""
    return pickle.dumps((publication, assignments), protocol=pickle.HIGHEST_PROTOCOL)
