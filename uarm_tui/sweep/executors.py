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
import logging
from typing import Any, Iterator, Protocol, Sequence

from uarm_tui.errors import UarmError, install_hint
from uarm_tui.subprocesses import start_method, worker_context
from uarm_tui.sweep.plan import Run
from uarm_tui.sweep.worker import Outcome, Task, execute, failure, pool_worker_init, ray_entry

MAX_RETRIES = 3  # attempts after the first when a worker process is lost
RAY_INSTALL = install_hint("ray")
RAY_CLIENT_INSTALL = f"{RAY_INSTALL}; its ray[client] has the Ray Client"
LOCAL_RAY = "local"  # ray.init's address for a new local Ray, even where a cluster runs
FORKSERVER_PRELOAD = ["uarm_tui.sweep.forkserver_lifeline", "uarm_tui.sweep.worker", "uarm_tui.learn.run", "uarm_tui.sim.config"]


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

        ctx = worker_context(FORKSERVER_PRELOAD)
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=pool_worker_init)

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


def import_ray(address: str | None = None) -> Any:
    """Ray, or one line saying which extra installs what ``address`` needs."""
    try:
        import ray
    except ImportError:
        raise UarmError(f"--ray needs Ray, which is not installed here: {RAY_INSTALL}") from None
    if address is not None and address.startswith("ray://"):
        try:
            import grpc  # noqa: F401  (what ray[client] adds to Ray)
        except ImportError:
            raise UarmError(f"--ray {address} needs the Ray Client, which is not installed here: {RAY_CLIENT_INSTALL}") from None
    return ray


class RayExecutor:
    """Each run a Ray task: a new local Ray of our own (``address=None``, even where a
    ``ray start`` cluster runs), or a cluster (``"auto"``, ``ray://HOST:PORT``).

    An already initialised Ray session (a test fixture, a notebook) is used as it is and
    left running. :meth:`connect` may be called first (the command does, to say where
    the runs go before any file is written); ``cluster`` then says which Ray it is."""

    name = "ray"

    def __init__(self, address: str | None, task: Task = execute, max_retries: int = MAX_RETRIES,
                 num_cpus: int | None = None, purpose: str = "this sweep") -> None:
        self.address = address
        self.purpose = purpose  # what a new local Ray is started for (the summary says so)
        self.task = task
        self.max_retries = max_retries
        self.num_cpus = num_cpus
        self.workers = 0  # known once connected
        self.cluster = ""
        self._ray: Any = None
        self._owned = False
        self._watchdog: Any = None

    def connect(self) -> tuple[Any, bool]:
        if self._ray is not None:
            return self._ray, self._owned
        ray = import_ray(self.address)
        if ray.is_initialized():
            self._ray, self._owned = ray, False
            self._describe("the Ray session already running in this process")
            return ray, False
        kwargs: dict[str, Any] = {"logging_level": logging.ERROR, "log_to_driver": False}
        if self.address is None:  # a local Ray of our own; a cluster keeps its own settings
            kwargs["include_dashboard"] = False
            if self.num_cpus is not None:
                kwargs["num_cpus"] = self.num_cpus
        try:
            context = ray.init(address=self.address or LOCAL_RAY, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = self.address or "local Ray"
            raise UarmError(f"cannot start or reach Ray: {' '.join(str(exc).split())[:200]}", where) from None
        self._ray, self._owned = ray, True
        if self.address is None:
            import os

            from uarm_tui.sweep import watchdog

            self._watchdog = watchdog.start(os.getpid())  # its processes die with the sweep, even on SIGKILL
            self._describe(f"a new local Ray started for {self.purpose}")
        elif self.address.startswith("ray://"):
            self._describe(f"the Ray cluster at {self.address} (Ray Client)")
        else:
            info = getattr(context, "address_info", None) or {}
            self._describe(f"the Ray cluster at {info.get('gcs_address') or info.get('address') or self.address}")
        return ray, True

    def _describe(self, where: str) -> None:
        self.workers = max(1, int(self._ray.cluster_resources().get("CPU", 1)))
        from uarm_tui.numbers import plural

        self.cluster = f"{where}, {plural(self.workers, 'CPU')}"

    def close(self) -> None:
        """Shut down a Ray this executor started (a no-op otherwise, and when never connected)."""
        if self._ray is not None and self._owned:
            self._ray.shutdown()
        self._ray, self._owned = None, False
        if self._watchdog is not None:
            from uarm_tui.sweep import watchdog

            watchdog.stop(self._watchdog)
            self._watchdog = None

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
