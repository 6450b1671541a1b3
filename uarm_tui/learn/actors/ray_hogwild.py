"""Actor-learners beyond one machine (``train --hogwild --actors N --ray [ADDRESS]``): Gorila's parameter server, on Ray.

Why it is built so: docs/architecture.md, "Module notes", ``learn/actors/ray_hogwild.py``."""

from __future__ import annotations

import collections
import dataclasses
import os
import pickle
import random
import signal
import time
from typing import Any, Callable


from uarm_tui.errors import UarmError
from uarm_tui.learn.actors.driver import ActorStats
from uarm_tui.learn.actors.hogwild import numbered_assignment
from uarm_tui.learn.actors.host import MAX_RESTARTS, READY_SECONDS, ActorLost
from uarm_tui.learn.actors.messages import ActorSpec, Assignment
from uarm_tui.learn.actors.parameter_server import NetworkServer, ParameterServer, Reply
from uarm_tui.learn.episode import EpisodeResult, RecordChoice, StepRecord, record_decision, run_episode, steps_to_send
from uarm_tui.learn.agents import learner_entry
from uarm_tui.sim.interface import SharingEnv

ACTOR_CPUS = 1  # Ray CPUs per actor-learner: it plays without pause
WINDOW_BATCHES = 4  # numbers handed out at most this many batches per actor-learner past the next one to count


# --- an actor-learner -----------------------------------------------------------------------------
class RayActorLearner:
    """One Ray actor: a simulator, a learner and its copy of the values (``learn/actors/ray_values.py``:
    a table's rows or a network's weights, with them as last pulled, what a push's differences are from)."""

    def __init__(self, spec: ActorSpec, shape: tuple[int, int, float] | None, values: Any) -> None:
        from uarm_tui.learn.actors.ray_values import copy_of
        from uarm_tui.learn.agents import make_agent
        from uarm_tui.sim.factory import make_env

        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # the run's process decides what a Ctrl-C means
        except ValueError:  # not the worker's main thread
            pass
        spec.register_learner()
        self.index = spec.index
        self.env = make_env(spec.scene)
        self.counter: SharingEnv | None = self.env if isinstance(self.env, SharingEnv) else None
        self.sharer: SharingEnv | None = self.counter if spec.share_simulated else None
        if self.sharer is not None:
            self.sharer.share_simulated()
        self.copy = copy_of(spec, self.env, shape, values)
        self.agent = make_agent(spec.agent, self.copy.values, spec.learn, self.env, spec.seed)

    def pid(self) -> int:
        return os.getpid()

    def play(self, assignments: list[Assignment], pull: Any, simulated: list[bytes]) -> Reply:
        """Take the pull, play the episodes learning on the copy, and push what changed."""
        started, cpu = time.perf_counter(), time.process_time()
        self.copy.take(pull)
        duplicated = 0
        sharer, counter = self.sharer, self.counter
        for blob in simulated if sharer is not None else ():
            entries = pickle.loads(blob)  # from the run's process, which had them from another actor-learner
            duplicated += len(entries) - sharer.add_simulated(entries)
        physics = counter.simulated_count if counter is not None else 0
        results, learnt = [], []
        for a in assignments:
            heard: list = []
            r = run_episode(
                self.env, self.agent, a.episode, a.epsilon, random.Random(a.seed), record=a.record,
                reset_seed=a.reset_seed, gripper=a.gripper, on_transition=lambda *t: heard.append(t),
            )
            learnt.extend(self.copy.learnt_from(heard))
            if r.steps is not None:
                r = dataclasses.replace(r, steps=steps_to_send(r, a.record))
            results.append(dataclasses.replace(r, actor=self.index))
        self.agent.flush()  # a deferred update (SARSA's) belongs in this push, as begin_episode would apply it
        push = self.copy.push()
        fresh = sharer.take_simulated() if sharer is not None else []
        blob = pickle.dumps(fresh, protocol=pickle.HIGHEST_PROTOCOL) if fresh else b""
        physics = (counter.simulated_count if counter is not None else 0) - physics
        return Reply(results, push, time.process_time() - cpu, time.perf_counter() - started, physics, blob, duplicated, learnt)


# --- the run's process --------------------------------------------------------------------------
@dataclasses.dataclass
class ServerStats(ActorStats):
    """The actor-learners' counts, with the parameter server's message costs."""

    round_trips: int = 0
    push_bytes: int = 0
    pull_bytes: int = 0
    pushed_rows: int = 0
    pulled_rows: int = 0
    round_trip_seconds: float = 0.0  # submit to reply taken, summed (wall: includes the actors' play)
    # the run's process's CPU (its main thread's) per part of a round trip:
    server_cpu: float = 0.0  # the parameter server's: merging pushes, making pulls
    handout_cpu: float = 0.0  # making the episodes' assignments
    message_cpu: float = 0.0  # Ray's: sending a request, taking a reply in
    relay_cpu: float = 0.0  # its CPU taking in simulated transitions and passing them on (share_simulated)
    relay_bytes: int = 0  # those transitions' bytes, in and out

    def report(self, wall: float) -> dict[str, Any]:
        out = super().report(wall)
        n = self.round_trips or 1
        out["parameter_server"] = {
            "round_trips": self.round_trips, "push_bytes": self.push_bytes, "pull_bytes": self.pull_bytes,
            "bytes_per_push": round(self.push_bytes / n, 1), "bytes_per_pull": round(self.pull_bytes / n, 1),
            "rows_per_push": round(self.pushed_rows / n, 2), "rows_per_pull": round(self.pulled_rows / n, 2),
            "overhead_ms_per_round_trip": round(1000 * max(0.0, self.round_trip_seconds - self.busy_seconds) / n, 3),
            "server_cpu_ms_per_round_trip": round(1000 * self.server_cpu / n, 3),
            "handout_cpu_ms_per_round_trip": round(1000 * self.handout_cpu / n, 3),
            "message_cpu_ms_per_round_trip": round(1000 * self.message_cpu / n, 3),
            "relay_cpu_ms_per_round_trip": round(1000 * self.relay_cpu / n, 3),
            "relay_bytes_per_round_trip": round(self.relay_bytes / n, 1),
        }
        return out


def host_on_ray(run_: Any, address: str) -> None:
    """``--hogwild --ray [ADDRESS]``: the run's actor-learners become Ray actors around a
    parameter server in this process. Ray must be importable now (one line otherwise)."""
    from uarm_tui.hosting.ray_connection import import_ray

    import_ray(address)
    run_.actors = RayHogwildDriver(run_, address)


class RayHogwildDriver:
    """Owned by a :class:`~uarm_tui.learn.run.TrainingRun` with ``actor_mode = "hogwild"``
    on Ray: the calls of :class:`~uarm_tui.learn.actors.hogwild.HogwildDriver`."""

    round_done = True  # every episode counted is wholly in the table: a Ctrl-C may stop at any one
    # actor-learners keep what they simulate: relayed through this process, the transitions cost it
    # more than the merges do and the actors more to add than to simulate (bench_hogwild_ray.py --shared)
    share_simulated = False

    def __init__(self, trainer: Any, address: str = "local") -> None:
        self.trainer = trainer
        learn = trainer.learn
        self.n = learn.actors
        self.k = learn.publish_every
        self.address = address
        self.limit = learn.max_episodes
        self.record: RecordChoice | None = None
        self.pool_factory = None
        self.stats = ServerStats(self.n, where="Ray actor-learners", per_actor=[0] * self.n, hogwild=True)
        self.server: ParameterServer | NetworkServer | None = None
        self._ray: Any = None
        self._connection: Any = None
        self._remote: Any = None
        self._actors: list[Any] = []
        self._pids: list[int] = []
        self._refs: list[Any] = []  # each actor-learner's reply in flight, or None
        self._sent: list[float] = []  # when it was sent
        self._held: list[list[int]] = []  # the numbers of its batch out
        self._outbox: list[list[bytes]] = []
        self._again: collections.deque[list[int]] = collections.deque()  # batches a lost actor held: handed out first
        self._next = 0
        self._done: dict[int, EpisodeResult] = {}
        self._restarts = [0] * self.n

    # --- what the trainer calls ------------------------------------------------------
    def next_result(self, on_step: Callable[[StepRecord], None] | None = None) -> EpisodeResult | None:
        """The next episode in number order (None: past the limit)."""
        if self.server is None:
            self._start()
        k = self.trainer.progress.episodes + 1
        if k > self.limit:
            return None
        while k not in self._done:
            self._feed(k)
            self._collect(k, 0.5)
        r = self._done.pop(k)
        self.stats.per_actor[r.actor or 0] += 1
        if self.n == 1:
            r = dataclasses.replace(r, actor=None)  # as a serial run logs it
        if on_step is not None and r.steps is not None:
            for s in r.steps:
                on_step(s)
        return r

    def close(self) -> None:
        """Drop the batches still out (kill their actors), shut down a Ray started here.
        The global table is the trainer's own already."""
        for i in range(len(self._actors)):
            self._kill(i)
        self._actors, self._refs = [], []
        if self._connection is not None:
            self._connection.close()
            self._connection = None
        self.stats.restarts = sum(self._restarts)
        self._done.clear()
        self._again.clear()

    def pids(self) -> list[int]:
        """Each actor-learner's process id (on its node), as it last started."""
        return list(self._pids)

    # --- starting ----------------------------------------------------------------------
    def _start(self) -> None:
        from uarm_tui.hosting.ray_connection import LOCAL_RAY, RayConnection

        t = self.trainer
        table = t.learner.values
        kind = learner_entry(t.learner.name).hogwild
        if kind not in ("table", "network"):
            raise UarmError(f"--hogwild --ray: {t.learner.name}'s actor-learners cannot share its values")
        self.server = ParameterServer(table, self.n) if kind == "table" else NetworkServer(table, self.n)
        self._next = t.progress.episodes + 1
        started = time.perf_counter()
        local = self.address == LOCAL_RAY
        self._connection = RayConnection(
            None if local else self.address, num_cpus=max(os.cpu_count() or 1, self.n) if local else None,
            purpose="these actor-learners",
        )
        ray, _ = self._connection.connect()
        self._ray = ray
        cpus = self._connection.workers
        if cpus < self.n * ACTOR_CPUS:
            raise UarmError(
                f"--hogwild --actors {self.n} on Ray needs {self.n * ACTOR_CPUS} CPUs (one per actor-learner); "
                f"{self._connection.cluster.rsplit(', ', 1)[0]} has {cpus}"
            )
        self.stats.where = f"Ray actor-learners around a parameter server in the run's process ({self._connection.cluster})"
        self._remote = ray.remote(num_cpus=ACTOR_CPUS, max_restarts=0)(RayActorLearner)
        self._actors = [None] * self.n
        self._pids = [0] * self.n
        self._refs = [None] * self.n
        self._sent = [0.0] * self.n
        self._held = [[] for _ in range(self.n)]
        sharing = self.share_simulated and isinstance(t.env, SharingEnv)
        self._outbox = [[] for _ in range(self.n)] if sharing else []
        full = ray.put(table.published(None))
        for i in range(self.n):
            self._actors[i] = self._make(i, full)
        self._await_ready(list(range(self.n)))
        self.stats.wait_seconds += time.perf_counter() - started

    def _make(self, i: int, full: Any) -> Any:
        t = self.trainer
        spec = ActorSpec(t.env.scene, t.learn, t.learner.name, t.seed, i, bool(self._outbox))
        table = t.learner.values
        shape = (table.n_states, table.n_actions, table.q_init) if isinstance(self.server, ParameterServer) else None
        return self._remote.remote(spec, shape, full)

    def _await_ready(self, which: list[int]) -> None:
        ray = self._ray
        for i in which:
            while True:
                try:
                    self._pids[i] = ray.get(self._actors[i].pid.remote(), timeout=READY_SECONDS)
                    break
                except ray.exceptions.GetTimeoutError:
                    raise ActorLost(f"Ray actor-learner {i} did not start in {READY_SECONDS:g} s") from None
                except ray.exceptions.RayActorError:
                    self._count_loss(i)
                    self._kill(i)
                    self._actors[i] = self._make(i, ray.put(self.trainer.learner.values.published(None)))

    def _count_loss(self, i: int) -> None:
        self._restarts[i] += 1
        if self._restarts[i] > MAX_RESTARTS:
            raise ActorLost(f"Ray actor-learner {i} was lost {self._restarts[i]} times")

    def _kill(self, i: int) -> None:
        try:
            self._ray.kill(self._actors[i], no_restart=True)
        except Exception:  # gone already, or its cluster is
            pass

    def _lost(self, i: int) -> None:
        """Actor-learner ``i`` is gone: a new one from the server's values; its batch is played again."""
        assert self.server is not None
        self._count_loss(i)
        if self._held[i]:
            self._again.appendleft(self._held[i])
        self._held[i], self._refs[i] = [], None
        if self._outbox:
            self._outbox[i] = []  # the new one's cache starts empty and fills as it plays
        self._kill(i)
        self.server.restarted(i)
        self._actors[i] = self._make(i, self._ray.put(self.trainer.learner.values.published(None)))
        self._await_ready([i])

    # --- handing out and taking in ---------------------------------------------------------
    def _assignment(self, episode: int, actor: int) -> Assignment:
        return numbered_assignment(self.trainer, episode, actor, record_decision(self.record, episode))

    def _numbers(self, k: int) -> list[int]:
        """The next batch to hand out (empty: at the limit, or the window is full)."""
        if self._again:
            return self._again.popleft()
        hi = min(self.limit, k + WINDOW_BATCHES * self.n * self.k, self._next + self.k - 1)
        if self._next > hi:
            return []
        out = list(range(self._next, hi + 1))
        self._next = hi + 1
        return out

    def _submit(self, i: int, k: int) -> None:
        assert self.server is not None
        numbers = self._numbers(k)
        if not numbers:
            return
        s, clock = self.stats, time.thread_time  # this thread's CPU only (Ray's own threads run beside it)
        t0 = clock()
        pull = self.server.pull(i)
        t1 = clock()
        known: list[bytes] = []
        if self._outbox:
            known, self._outbox[i] = self._outbox[i], []
            s.relay_bytes += sum(map(len, known))
        assignments = [self._assignment(e, i) for e in numbers]
        t2 = clock()
        self._held[i] = numbers
        self._sent[i] = time.perf_counter()
        self._refs[i] = self._actors[i].play.remote(assignments, pull, known)
        t3 = clock()
        s.server_cpu += t1 - t0
        s.handout_cpu += t2 - t1
        s.message_cpu += t3 - t2
        s.pull_bytes += pull.nbytes
        s.pulled_rows += len(pull)

    def _feed(self, k: int) -> None:
        for i in range(self.n):
            if self._refs[i] is None:
                self._submit(i, k)

    def _collect(self, k: int, timeout: float) -> None:
        """Take in every reply waiting (after at most ``timeout`` seconds); hand each its next batch."""
        ray = self._ray
        by_ref = {ref: i for i, ref in enumerate(self._refs) if ref is not None}
        if not by_ref:
            return
        done, _ = ray.wait(list(by_ref), num_returns=1, timeout=timeout)
        if done:
            done, _ = ray.wait(list(by_ref), num_returns=len(by_ref), timeout=0)
        for ref in done:
            i = by_ref[ref]
            t0 = time.thread_time()
            try:
                reply = ray.get(ref)
            except ray.exceptions.RayActorError:
                self._lost(i)
                continue
            self.stats.message_cpu += time.thread_time() - t0
            self._take(i, reply)
            self._submit(i, k)

    def _take(self, i: int, reply: Reply) -> None:
        assert self.server is not None
        s = self.stats
        s.round_trips += 1
        s.round_trip_seconds += time.perf_counter() - self._sent[i]
        s.push_bytes += reply.push.nbytes
        s.pushed_rows += len(reply.push)
        cpu = time.thread_time()
        self.server.merge(i, reply.push)
        if reply.learnt_from:
            self.server.note_learnt(reply.learnt_from)
        s.server_cpu += time.thread_time() - cpu
        self._refs[i], self._held[i] = None, []
        for r in reply.results:
            self._done[r.episode] = r
        s.played += len(reply.results)
        s.cpu_seconds += reply.cpu
        s.busy_seconds += reply.busy
        s.physics += reply.physics
        s.duplicated += reply.duplicated
        s.rounds += 1
        relay = time.thread_time()
        if reply.simulated and self._outbox:
            entries = pickle.loads(reply.simulated)  # from our own actor-learner, over Ray
            s.duplicated += len(entries) - self.trainer.env.add_simulated(entries)
            for j, out in enumerate(self._outbox):
                if j != i:
                    out.append(reply.simulated)
            s.relay_cpu += time.thread_time() - relay
            s.relay_bytes += len(reply.simulated)
