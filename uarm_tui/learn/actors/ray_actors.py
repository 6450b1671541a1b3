"""Actors as Ray actors (``train --actors N --ray [ADDRESS]``): on a new local Ray, a
running cluster (``auto``, ``HOST:PORT``) or through the Ray Client (``ray://HOST:PORT``).

Why it is built so: docs/architecture.md, "Module notes", ``learn/actors/ray_actors.py``.
"""

from __future__ import annotations

import os
import signal
from typing import Any, Callable

from uarm_tui.errors import UarmError
from uarm_tui.hosting.ray_connection import LOCAL_RAY, RayConnection, import_ray
from uarm_tui.learn.actors.host import READY_SECONDS, ActorHost, ActorLost, answer
from uarm_tui.learn.actors.messages import ActorSpec, Batch, Restore

ACTOR_CPUS = 1  # Ray CPUs per actor (see the module's docstring)


def ray_pool(address: str) -> Callable[[list[ActorSpec], Callable[[], Any]], "RayActors"]:
    """A pool factory for :meth:`~uarm_tui.learn.run.TrainingRun.host_actors`. Ray (and,
    for ``ray://``, its client) must be importable now: refused in one line before any
    file is written. Ray itself is reached when the actors start."""
    import_ray(address)

    def factory(specs: list[ActorSpec], full: Callable[[], Any]) -> RayActors:
        return RayActors(specs, full, address)

    return factory


class RayHostedActor:
    """One Ray actor's state: an actor answering requests, as a local process does."""

    def __init__(self, spec: ActorSpec, values: Any, restore: Restore | None = None) -> None:
        from uarm_tui.learn.actors.actor import Actor

        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # the learner decides what a Ctrl-C means
        except ValueError:  # not the worker's main thread: Ray's own handling stands
            pass
        self.actor = Actor(spec, values, restore)

    def pid(self) -> int:
        return os.getpid()

    def serve(self, request: bytes) -> bytes:
        return answer(self.actor, request)


class RayActors(ActorHost):
    """N Ray actors; the learner stays in the calling process. ``address``: ``"local"``
    (a new local Ray of our own), ``"auto"``, ``HOST:PORT`` or ``ray://HOST:PORT``."""

    def __init__(self, specs: list[ActorSpec], full: Callable[[], Any], address: str = LOCAL_RAY) -> None:
        super().__init__(specs, full)
        self._actors: list[Any] = [None] * self.n
        self._pids: list[int] = [0] * self.n
        self._refs: list[Any] = [None] * self.n  # each actor's reply in flight
        local = address == LOCAL_RAY
        self._connection = RayConnection(
            None if local else address, num_cpus=max(os.cpu_count() or 1, self.n) if local else None, purpose="these actors",
        )
        ray, _ = self._connection.connect()
        self._ray = ray
        try:
            cpus = self._connection.workers
            if cpus < self.n * ACTOR_CPUS:
                raise UarmError(
                    f"--actors {self.n} on Ray needs {self.n * ACTOR_CPUS} CPUs (one per actor); "
                    f"{self._connection.cluster.rsplit(', ', 1)[0]} has {cpus}"
                )
            self.where = f"Ray actors ({self._connection.cluster})"
            self._remote = ray.remote(num_cpus=ACTOR_CPUS, max_restarts=0)(RayHostedActor)
            values = ray.put(full())  # stored once for every actor
            for i in range(self.n):
                self._actors[i] = self._remote.remote(specs[i], values)
            self._await_ready(list(range(self.n)))
        except BaseException:
            self.close()
            raise

    def _await_ready(self, which: list[int]) -> None:
        ray = self._ray
        refs = [self._actors[i].pid.remote() for i in which]
        try:
            pids = ray.get(refs, timeout=READY_SECONDS)
        except ray.exceptions.GetTimeoutError:
            raise ActorLost(f"Ray actors {which} did not start in {READY_SECONDS:g} s") from None
        except ray.exceptions.RayActorError as exc:
            raise ActorLost(f"a Ray actor died while starting: {' '.join(str(exc).split())[:300]}") from None
        for i, pid in zip(which, pids):
            self._pids[i] = pid

    def _restart(self, i: int) -> None:
        self._count_loss(i)
        self._kill(i)
        self._actors[i] = self._remote.remote(self.specs[i], self.full(), self._restore[i])
        self._await_ready([i])

    def _kill(self, i: int) -> None:
        try:
            self._ray.kill(self._actors[i], no_restart=True)
        except Exception:  # gone already, or its cluster is
            pass

    def submit(self, i: int, request: bytes) -> None:
        """Send actor ``i`` a request made by :func:`~uarm_tui.learn.actors.host.request`."""
        self._last[i] = request
        self._refs[i] = self._actors[i].serve.remote(request)

    def ready(self, timeout: float) -> list[int]:
        """Actors whose reply (or loss) is waiting, after at most ``timeout`` seconds."""
        by_ref = {ref: i for i, ref in enumerate(self._refs) if ref is not None}
        if not by_ref:
            return []
        wait = self._ray.wait
        done, _ = wait(list(by_ref), num_returns=1, timeout=timeout)
        if done:
            done, _ = wait(list(by_ref), num_returns=len(by_ref), timeout=0)
        return sorted(by_ref[r] for r in done)

    def collect(self, i: int) -> Batch:
        """Actor ``i``'s reply to its request (started again and asked again if lost)."""
        lost = self._ray.exceptions.RayActorError
        while True:
            try:
                data = self._ray.get(self._refs[i])
            except lost:
                self._restart(i)
                self._refs[i] = self._actors[i].serve.remote(self._last[i])
                continue
            self._refs[i] = None
            return self._reply(i, data)

    def pids(self) -> list[int]:
        """Each actor's process id (on its node), as it last started."""
        return list(self._pids)

    def close(self) -> None:
        """Kill the actors, and shut down a Ray started for them."""
        for i in range(self.n):
            if self._actors[i] is not None:
                self._kill(i)
                self._actors[i] = None
        self._connection.close()
