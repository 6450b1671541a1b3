"""Where runs execute: in this process, on a local process pool, or as Ray tasks.

Each executor turns a list of runs into ``(run, outcome)`` pairs as runs finish
(in completion order, not grid order) and honours the stop latch: once it is
pressed, no new run is dispatched, and none is waiting in a queue either (at
most one run per worker is ever handed out, so every run handed out is
executing); runs already executing finish and are yielded; a second Ctrl-C (a ``KeyboardInterrupt``) cancels them at once (pool
workers are terminated, Ray tasks force-cancelled) and their runs are not
recorded. A worker that dies (killed, out of memory) costs only the runs in
flight: the pool is rebuilt and they are retried, as Ray retries a lost
worker's task (``max_retries``); a run that keeps killing its worker is
recorded as an error after its retries.
"""

from __future__ import annotations

import collections
from typing import Any, Iterator, Protocol, Sequence

from uarm_tui.errors import UarmError
from uarm_tui.hosting.processes import LIFELINE, start_method, worker_context
from uarm_tui.hosting.ray_connection import RayConnection
from uarm_tui.sweep.plan import Run
from uarm_tui.sweep.worker import Outcome, Task, execute, failure, pool_worker_init, ray_entry

MAX_RETRIES = 3  # attempts after the first when a worker process is lost
FORKSERVER_PRELOAD = [LIFELINE, "uarm_tui.sweep.worker", "uarm_tui.learn.run", "uarm_tui.sim.config"]


class Stop(Protocol):
    pressed: bool


class Executor(Protocol):
    name: str
    workers: int

    def results(self, runs: Sequence[Run], stop: Stop) -> Iterator[tuple[Run, Outcome]]: ...


class SerialExecutor:
    """One run after the other in this process (``--workers 1``)."""

    name = "serial"
    workers = 1

    def __init__(self, task: Task = execute) -> None:
        self.task = task

    def results(self, runs: Sequence[Run], stop: Stop) -> Iterator[tuple[Run, Outcome]]:
        for run in runs:
            if stop.pressed:
                return
            yield run, self.task(run)


class PoolExecutor:
    """A local pool of worker processes (``--workers N``)."""

    name = "process pool"

    def __init__(self, workers: int, task: Task = execute, max_retries: int = MAX_RETRIES) -> None:
        self.workers = workers
        self.task = task
        self.max_retries = max_retries
        self.method = start_method()

    def _pool(self) -> Any:
        from concurrent.futures import ProcessPoolExecutor

        from uarm_tui.learn.agents import LEARNERS

        ctx = worker_context(FORKSERVER_PRELOAD)
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=pool_worker_init,
                                   initargs=(tuple(LEARNERS.values()),))  # one registered at run time too

    def results(self, runs: Sequence[Run], stop: Stop) -> Iterator[tuple[Run, Outcome]]:
        """A dead worker breaks the whole pool and loses every run in flight, so the
        culprit is unknown: the lost runs become suspects, and a suspect runs alone
        in the next pool. Only a loss while alone counts against a run's retries.
        Three different runs lost alone in a row, with nothing finishing between
        them, mean that workers cannot run at all: that is an error, not a retry."""
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        queue = collections.deque(runs)
        losses: collections.Counter[str] = collections.Counter()
        suspects: set[str] = set()
        dying: set[str] = set()  # runs lost alone since the last run finished
        in_flight: dict[Any, Run] = {}
        pool = self._pool()
        stopping = False
        try:
            while True:
                if stop.pressed and not stopping:  # queued but not started: give them back
                    stopping = True
                    for f in [f for f in in_flight if f.cancel()]:
                        del in_flight[f]
                lost: list[Run] = []
                while queue and not stop.pressed and len(in_flight) < self.workers:
                    if queue[0].key in suspects and in_flight or any(r.key in suspects for r in in_flight.values()):
                        break  # a suspect runs with nothing beside it
                    run = queue.popleft()
                    try:
                        in_flight[pool.submit(self.task, run)] = run
                    except BrokenProcessPool:
                        lost.append(run)
                        break
                if not in_flight and not lost:
                    return
                done = wait(list(in_flight), timeout=0.2, return_when=FIRST_COMPLETED)[0] if in_flight else ()
                for f in done:
                    run = in_flight.pop(f)
                    if f.cancelled():
                        continue
                    try:
                        outcome = f.result()
                    except BrokenProcessPool:
                        lost.append(run)
                        continue
                    except Exception as exc:  # the run could not be sent or its row returned
                        outcome = failure(run, exc, 0.0)
                    dying.clear()
                    yield run, outcome
                if lost:  # a worker died: every run in flight is lost with the pool
                    lost += list(in_flight.values())
                    in_flight.clear()
                    pool.shutdown(wait=False, cancel_futures=True)
                    if len(lost) == 1 and lost[0].key in suspects:
                        losses[lost[0].key] += 1
                        dying.add(lost[0].key)
                        if len(dying) >= 3:
                            raise UarmError(
                                f"worker processes die before finishing any run ({len(dying)} different runs lost in a row); "
                                "run with --workers 1 to see why"
                            )
                    for run in reversed(lost):
                        if losses[run.key] > self.max_retries:
                            yield run, failure(run, RuntimeError(
                                f"worker process lost {losses[run.key]} times running it alone (killed or out of memory?)"), 0.0)
                        else:
                            suspects.add(run.key)
                            queue.appendleft(run)
                    pool = self._pool()
        except BaseException:  # a second Ctrl-C, or the caller gave up (a full disk)
            _terminate(pool)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _terminate(pool: Any) -> None:
    """Stop a pool's workers now (Python 3.14 has ``terminate_workers``; before, its processes)."""
    terminate = getattr(pool, "terminate_workers", None)
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()


class RayExecutor:
    """Each run a Ray task, on the Ray that :class:`~uarm_tui.hosting.ray_connection.RayConnection`
    reaches: a new local Ray of our own (``address=None``, even where a ``ray start``
    cluster runs), or a cluster (``"auto"``, ``ray://HOST:PORT``).

    :meth:`connect` may be called first (the command does, to say where the runs go
    before any file is written); ``cluster`` then says which Ray it is."""

    name = "ray"

    def __init__(self, address: str | None, task: Task = execute, max_retries: int = MAX_RETRIES) -> None:
        self.address = address
        self.task = task
        self.max_retries = max_retries
        self.connection = RayConnection(address, purpose="this sweep")

    @property
    def workers(self) -> int:
        """The cluster's CPUs (0 until connected): at most that many runs in flight."""
        return self.connection.workers

    @property
    def cluster(self) -> str:
        return self.connection.cluster

    def connect(self) -> tuple[Any, bool]:
        return self.connection.connect()

    def close(self) -> None:
        """Shut down a Ray this executor started (a no-op otherwise, and when never connected)."""
        self.connection.close()

    def results(self, runs: Sequence[Run], stop: Stop) -> Iterator[tuple[Run, Outcome]]:
        ray, _ = self.connect()
        remote = ray.remote(num_cpus=1, max_retries=self.max_retries)(ray_entry)
        queue = collections.deque(runs)
        in_flight: dict[Any, Run] = {}
        task_ref = ray.put(self.task)
        try:
            while True:
                while queue and not stop.pressed and len(in_flight) < self.workers:
                    run = queue.popleft()
                    in_flight[remote.options(num_cpus=run_cpus(run)).remote(task_ref, run)] = run
                if not in_flight:
                    return
                ready, _ = ray.wait(list(in_flight), num_returns=1, timeout=0.2)
                for ref in ready:
                    run = in_flight.pop(ref)
                    try:
                        outcome = ray.get(ref)
                    except Exception as exc:  # retries used up (WorkerCrashedError), or the task itself failed
                        if stop.pressed:
                            continue  # most likely the Ctrl-C reached Ray's processes too: redo it next time
                        outcome = failure(run, exc, 0.0)
                    yield run, outcome
        except BaseException:
            for ref in in_flight:
                try:
                    ray.cancel(ref, force=True)
                except Exception:
                    pass
            raise
        finally:
            self.close()


def run_cpus(run: Run) -> int:
    """The CPUs a Ray task asks for: one, or one per actor of a run with parallel actors
    (local processes of the task's worker; the learner mostly waits for them)."""
    return max(1, int(run.learn.get("actors", 1)))
