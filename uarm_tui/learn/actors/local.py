"""Actors as local processes, one pipe each; a lost process is started again.

Why it is built so: docs/architecture.md, "Module notes", ``learn/actors/local.py``."""

from __future__ import annotations

import dataclasses
import signal
from typing import Any, Callable

from uarm_tui.hosting.processes import LIFELINE
from uarm_tui.learn.actors.host import READY_SECONDS, ActorHost, ActorLost, answer
from uarm_tui.learn.actors.messages import ActorSpec, Batch, Restore

ACTOR_PRELOAD = [LIFELINE, "uarm_tui.learn.actors.actor", "uarm_tui.sim.factory"]


def _serve(conn: Any, spec: ActorSpec, values: Any, restore: Restore | None = None) -> None:
    """A process's whole life: build the actor, then answer requests until told to stop."""
    from multiprocessing.reduction import recv_handle

    from uarm_tui.hosting.lifeline import die_with_parent
    from uarm_tui.learn.actors.actor import Actor
    from uarm_tui.learn.shared_table import SharedSegment

    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    table = SharedSegment(spec.table_bytes, recv_handle(conn), "transition table") if spec.table_bytes else None
    actor = Actor(spec, values, restore, None if table is None else memoryview(table.map))
    conn.send_bytes(b"ready")
    while True:
        try:
            data = conn.recv_bytes()
        except EOFError:
            return
        if not data:
            return
        conn.send_bytes(answer(actor, data))


class LocalActors(ActorHost):
    """N actor processes. ``submit(i, publication, assignments)`` sends a request;
    ``collect(i)`` waits for its :class:`Batch`; ``ready()`` lists actors whose
    reply is waiting. ``full()`` gives the values a restarted actor starts from."""

    where = "local processes"

    def __init__(self, specs: list[ActorSpec], full: Callable[[], Any]) -> None:
        from uarm_tui.hosting.processes import worker_context

        # a network's actors fork from a server that has imported torch and torch._dynamo already (2.5 s each otherwise)
        from uarm_tui.learn.agents import learner_entry
        from uarm_tui.learn.function_values import TORCH_PRELOAD_MODULES

        torch = list(TORCH_PRELOAD_MODULES) if specs and learner_entry(specs[0].agent).needs_torch else []
        self._ctx = worker_context(ACTOR_PRELOAD + torch)
        if specs and specs[0].share_simulated and specs[0].table_bytes:
            from uarm_tui.learn.shared_table import SharedSegment

            # on one machine the actors read each other's transitions in place: no pickles
            self.table = SharedSegment(specs[0].table_bytes, what="transition table")
            specs = [dataclasses.replace(s, share_simulated=False) for s in specs]
        else:
            specs = [dataclasses.replace(s, table_bytes=0) for s in specs]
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
        if self.table is not None:
            from multiprocessing.reduction import send_handle

            try:
                send_handle(parent, self.table.fd, proc.pid)
            except OSError:
                pass  # it died already: _await_ready starts it again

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
        if self.table is not None:
            self.table.close()
            self.table = None
