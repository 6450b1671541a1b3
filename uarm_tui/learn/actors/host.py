"""What every host of actors (local processes, Ray actors) does the same way: the
request and reply bytes (:func:`request`, :func:`answer`), a failed or lost actor
in one line, and :class:`ActorHost`, the per-actor bookkeeping both hosts share
(a request in flight, its :class:`~uarm_tui.learn.actors.messages.Restore`, the
losses counted against :data:`MAX_RESTARTS`)."""

from __future__ import annotations

import dataclasses
import pickle
from typing import Any, Callable

from uarm_tui.errors import UarmError
from uarm_tui.learn.actors.messages import ActorSpec, Assignment, Batch, Restore
from uarm_tui.settings import one_line

MAX_RESTARTS = 10  # restarts of one actor in one run before the run gives up
READY_SECONDS = 120.0  # an actor that has not started by then is not going to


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
    table: Any = None  # a local host's shared transition table (a SharedSegment), which the learner's env reads too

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


def request(publication: bytes, assignments: list[Assignment]) -> bytes:
    """A request: a pickled :class:`Publication` (the same bytes for every actor of a
    round) and the actor's own assignments."""
    return pickle.dumps((publication, assignments), protocol=pickle.HIGHEST_PROTOCOL)
