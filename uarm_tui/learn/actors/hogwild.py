"""Actor-learners on one shared table (``[learn] actor_mode = "hogwild"``, ``--hogwild``).

Why it is built so: docs/architecture.md, "Module notes", ``learn/actors/hogwild.py``."""

from __future__ import annotations

import collections
import dataclasses
import pickle
import random
import signal
import time
from typing import Any, Callable

from uarm_tui.learn.actors.driver import ActorStats
from uarm_tui.learn.actors.host import MAX_RESTARTS, READY_SECONDS, ActorLost
from uarm_tui.learn.actors.messages import ActorSpec, Assignment
from uarm_tui.learn.episode import (
    EpisodeResult, StepRecord, episode_seed, exploring_positions, exploring_start, reset_seed, run_episode, steps_to_send,
    RecordChoice, record_decision,
)
from uarm_tui.learn.shared_table import SharedSegment
from uarm_tui.sim.interface import SharingEnv

BATCHES_AHEAD = 2  # batches of ``publish_every`` numbers queued at each child: it never waits for the parent
WINDOW_BATCHES = 4  # numbers handed out beyond the next one to count: this many batches per actor-learner
PRELOAD = ["uarm_tui.hosting.forkserver_lifeline", "uarm_tui.learn.actors.hogwild", "uarm_tui.sim.factory"]


@dataclasses.dataclass(frozen=True)
class Played:
    """A child's report of one episode: its result and the rows it created (the parent's
    record of which rows exist), with the work it took."""

    result: EpisodeResult
    created: list  # what the share needs beyond the episode (a table: the rows created)
    cpu: float  # a child's CPU seconds so far (sent with its last report: one clock read per process, not per episode)
    physics: int
    duplicated: int = 0  # transitions it simulated that another process had put in the shared table meanwhile


def play(
    env: Any, agent: Any, a: Assignment, actor: int, on_step: Callable[[StepRecord], None] | None = None,
    transitions: list | None = None,
) -> EpisodeResult:
    """One episode of an actor-learner: acting and learning on the shared values
    (``transitions``: a list that hears every step)."""
    heard = None if transitions is None else (lambda *t: transitions.append(t))
    r = run_episode(
        env, agent, a.episode, a.epsilon, random.Random(a.seed), record=a.record, on_step=on_step,
        reset_seed=a.reset_seed, gripper=a.gripper, on_transition=heard,
    )
    if actor > 0 and r.steps is not None:  # a child's records travel built, and only those that are kept
        r = dataclasses.replace(r, steps=steps_to_send(r, a.record))
    return dataclasses.replace(r, actor=actor)


def numbered_assignment(t: Any, episode: int, actor: int, record: "bool | str") -> Assignment:
    """Episode ``episode`` for ``actor`` of trainer ``t``: every draw seeded from (run seed,
    episode number), as in a serial run; the exploration rate the actor's."""
    return Assignment(
        episode, t.learn.actor_epsilon_for(episode, actor), episode_seed(t.seed, episode),
        None if t.layouts == 1 else reset_seed(t.seed, episode),
        exploring_start(t.seed, episode, t.learn.exploring_starts, exploring_positions(t.env, t.learn)),
        record,
    )


def _physics(counter: SharingEnv | None) -> int:
    """Transitions simulated with physics so far by the env ``counter`` (None: an env
    that does not count them; asked once, since a Protocol isinstance costs ~35 us)."""
    return int(counter.simulated_count) if counter is not None else 0


def _learn(conn: Any, spec: ActorSpec, share_args: tuple, size: int) -> None:
    """A child's whole life: map the shared values (and the shared transition table, when
    ``spec.table_bytes``), then play what it is handed until told to stop."""
    from multiprocessing.reduction import recv_handle

    from uarm_tui.learn.actors.shares import child_share
    from uarm_tui.learn.agents import make_agent
    from uarm_tui.sim.factory import make_env
    from uarm_tui.hosting.lifeline import die_with_parent

    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    spec.register_learner()
    segment = SharedSegment(size, recv_handle(conn))
    share = child_share(share_args[0])
    env = make_env(spec.scene)
    counter: SharingEnv | None = env if isinstance(env, SharingEnv) else None
    table = None
    if spec.table_bytes and counter is not None:
        transitions_segment = SharedSegment(spec.table_bytes, recv_handle(conn), "transition table")
        table = counter.share_through(memoryview(transitions_segment.map), spec.index, spec.learn.actors)
    values = share.values(share_args, segment, env, spec)
    agent = make_agent(spec.agent, values, spec.learn, env, spec.seed)
    started = time.process_time()
    conn.send_bytes(b"ready")
    while True:
        try:
            data = conn.recv_bytes()
        except EOFError:
            return
        if not data:
            agent.flush()  # a deferred update (SARSA's after a truncation) belongs in the table
            conn.send_bytes(pickle.dumps([Played(_stopped(), share.report(agent, []), time.process_time() - started, 0)]))
            return
        batch = pickle.loads(data)
        reports = []
        for a in batch:
            if segment.stop_requested:  # the run has stopped: an episode queued before that is not played
                reports.append(Played(_skipped(a.episode), [], 0.0, 0))
                continue
            physics = _physics(counter)
            twice = table.duplicated if table is not None else 0
            transitions: list | None = [] if share.wants_transitions else None
            r = play(env, agent, a, spec.index, transitions=transitions)
            twice = (table.duplicated if table is not None else 0) - twice
            reports.append(Played(r, share.report(agent, transitions or []), 0.0, _physics(counter) - physics, twice))
        conn.send_bytes(pickle.dumps(reports, protocol=pickle.HIGHEST_PROTOCOL))


def _stopped() -> EpisodeResult:
    """The marker a child sends as it stops (its last created rows ride on it)."""
    return EpisodeResult(0, False, 0.0, 0, 0, 0.0, 0, False)


def _skipped(episode: int) -> EpisodeResult:
    """The marker of an episode not played because the run had stopped (-episode)."""
    return EpisodeResult(-episode, False, 0.0, 0, 0, 0.0, 0, False)


class HogwildDriver:
    """Owned by a :class:`~uarm_tui.learn.run.TrainingRun` with ``actor_mode = "hogwild"``:
    the same calls as :class:`~uarm_tui.learn.actors.driver.ActorDriver` (``next_result``,
    ``round_done``, ``close``, ``stats``, ``record``, ``limit``)."""

    def __init__(self, trainer: Any) -> None:
        self.trainer = trainer
        learn = trainer.learn
        self.n = learn.actors
        self.batch = learn.publish_every  # episodes a child plays between two reports
        self.limit = learn.max_episodes
        self.record: RecordChoice | None = None
        self.stats = ActorStats(self.n, where="actor-learners on one shared table", per_actor=[0] * self.n, hogwild=True)
        self.pool_factory = None  # a Ray host is refused before this driver is made (check_actors)
        self.shared: Any = None  # a TableShare or a NetworkShare while the children run
        self._procs: list[Any] = []
        self._conns: list[Any] = []
        self._held: list[collections.deque[int]] = []  # numbers handed to each child, oldest first
        self._again: collections.deque[int] = collections.deque()  # numbers a lost child held: played first
        self._next = 0  # the next number never handed out
        self._done: dict[int, EpisodeResult] = {}
        self._restarts = [0] * self.n
        self._ctx: Any = None
        # read what the others simulated from one transition table in shared memory, in place
        # (sim/shared_transitions.py; bench_actors.py measures without: hogwild-own-cache)
        self.share_simulated = True
        self.shared_adam = False  # dqn: one Adam state for all (bench_actors measures it: hogwild-shared-adam)
        self._transitions: Any = None  # the shared transition table's segment while the children run
        self._table: Any = None  # this process's view of it
        self._counter: SharingEnv | None = None  # the run's env, if it counts its physics (asked once)
        self.own_cpu = 0.0  # this process's CPU while the children ran (stats.cpu_seconds counts every process)
        self._cpu_at_start = 0.0

    # --- what the trainer calls ------------------------------------------------------
    round_done = True  # every episode counted is wholly in the table: a Ctrl-C may stop at any one

    def next_result(self, on_step: Callable[[StepRecord], None] | None = None) -> EpisodeResult | None:
        """The next episode in number order, played here or by a child (None: past the limit)."""
        if self.shared is None:
            self._start()
        k = self.trainer.progress.episodes + 1
        if k > self.limit:
            return None
        while k not in self._done:
            self._feed(k)
            self._collect(0.0)
            if k in self._done:
                break
            mine = self._take_number(k)
            if mine is not None:
                self._play_here(mine, on_step if mine == k else None)
            else:
                self._collect(0.5)
        r = self._done.pop(k)
        self.stats.per_actor[r.actor or 0] += 1
        if on_step is not None and r.actor and r.steps is not None:
            for s in r.steps:
                on_step(s)
        return r

    def close(self) -> None:
        """Stop the children (each finishes its episode), then keep the table in this process."""
        if self.shared is None:
            return
        self.shared.segment.request_stop()
        for i, conn in enumerate(self._conns):
            self._stop_child(i, conn)
        self.trainer.learner.flush()
        self.shared.release(self.trainer.learner)
        self.shared = None
        if self._transitions is not None:
            self.stats.duplicated += self._table.duplicated
            self.trainer.env.unshare()
            self._transitions.close()
            self._transitions = self._table = None
        self.stats.restarts = sum(self._restarts)
        spent = time.process_time() - self._cpu_at_start
        self.own_cpu += spent
        self.stats.cpu_seconds += spent
        self._procs, self._conns, self._held = [], [], []
        self._again.clear()
        self._done.clear()

    # --- the parent's own share ------------------------------------------------------
    def _assignment(self, episode: int, actor: int) -> Assignment:
        return numbered_assignment(self.trainer, episode, actor, record_decision(self.record, episode))

    def _take_number(self, k: int) -> int | None:
        """The next number for this process to play (None: the window is full)."""
        if self._again:
            return self._again.popleft()
        if self._next > min(self.limit, k + WINDOW_BATCHES * self.batch * self.n):
            return None
        self._next += 1
        return self._next - 1

    def _play_here(self, episode: int, on_step: Callable[[StepRecord], None] | None) -> None:
        t = self.trainer
        physics = _physics(self._counter)
        transitions: list | None = [] if self.shared.wants_transitions else None
        r = play(t.env, t.learner, self._assignment(episode, 0), 0, on_step, transitions)
        if transitions is not None:
            self.shared.note_own(t.learner, transitions)
        self.stats.learner_physics += _physics(self._counter) - physics
        self.stats.played += 1
        self._done[episode] = r if self.n > 1 else dataclasses.replace(r, actor=None)

    # --- the children ----------------------------------------------------------------
    def _start(self) -> None:
        from uarm_tui.learn.actors.shares import share_of
        from uarm_tui.hosting.processes import worker_context

        t = self.trainer
        self.shared = share_of(t.learner, self.shared_adam)
        self._counter = t.env if isinstance(t.env, SharingEnv) else None
        self._cpu_at_start = time.process_time()
        self._next = t.progress.episodes + 1
        if self.n < 2:
            return
        started = time.perf_counter()
        from uarm_tui.learn.agents import learner_entry
        from uarm_tui.learn.function_values import TORCH_PRELOAD_MODULES

        torch = list(TORCH_PRELOAD_MODULES) if learner_entry(t.learner.name).needs_torch else []
        self._ctx = worker_context(PRELOAD + torch)
        self._procs = [None] * (self.n - 1)
        self._conns = [None] * (self.n - 1)
        self._held = [collections.deque() for _ in range(self.n - 1)]
        self.stats.relayed = self.share_simulated and self._counter is not None
        if self._counter is not None and self.share_simulated:
            self._transitions = SharedSegment(self._counter.shared_table_bytes(self.n), what="transition table")
            self._table = self._counter.share_through(memoryview(self._transitions.map), 0, self.n)
        for i in range(len(self._conns)):
            self._spawn(i)
        for i in range(len(self._conns)):
            self._await_ready(i)
        self.stats.wait_seconds += time.perf_counter() - started

    def _spec(self, i: int) -> ActorSpec:
        t = self.trainer
        table_bytes = 0 if self._transitions is None else self._transitions.size
        return ActorSpec(t.env.scene, t.learn, t.learner.name, t.seed, i + 1, False, table_bytes)

    def _spawn(self, i: int) -> None:
        from multiprocessing.reduction import send_handle

        shared = self.shared
        assert shared is not None
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(
            target=_learn, name=f"uarm-tui actor-learner {i + 1}", daemon=True,
            args=(child, self._spec(i), shared.child_args(), shared.segment.size),
        )
        proc.start()
        child.close()
        self._procs[i], self._conns[i] = proc, parent
        try:
            send_handle(parent, shared.segment.fd, proc.pid)
            if self._transitions is not None:
                send_handle(parent, self._transitions.fd, proc.pid)
        except OSError:
            pass  # it died already: _await_ready starts it again

    def _await_ready(self, i: int) -> None:
        """Wait for child ``i`` to say it is ready; one that dies first is started again."""
        while True:
            conn = self._conns[i]
            try:
                if conn.poll(READY_SECONDS) and conn.recv_bytes() == b"ready":
                    return
                raise ActorLost(f"actor-learner {i + 1} did not start in {READY_SECONDS:g} s")
            except (EOFError, OSError, ConnectionResetError):
                self._count_loss(i)
                self._reap(i)
                self._spawn(i)

    def _count_loss(self, i: int) -> None:
        self._restarts[i] += 1
        if self._restarts[i] > MAX_RESTARTS:
            raise ActorLost(f"actor-learner {i + 1} was lost {self._restarts[i]} times")

    def _reap(self, i: int) -> None:
        proc = self._procs[i]
        if proc is not None:
            if proc.is_alive():
                proc.kill()
            proc.join(5)
        if self._conns[i] is not None:
            self._conns[i].close()

    def _lost(self, i: int) -> None:
        """Child ``i`` died: start it again; the numbers it held are played again first."""
        self._count_loss(i)
        self._again.extend(sorted(self._held[i]))
        self._held[i].clear()
        self._reap(i)
        self._spawn(i)
        self._await_ready(i)

    def _feed(self, k: int) -> None:
        """Top every child up to BATCHES_AHEAD batches of numbers (within the window)."""
        for i, conn in enumerate(self._conns):
            while len(self._held[i]) < BATCHES_AHEAD * self.batch:
                numbers = []
                while len(numbers) < self.batch:
                    number = self._take_number(k)
                    if number is None:
                        break
                    numbers.append(number)
                if not numbers:
                    return
                try:
                    message = [self._assignment(e, i + 1) for e in numbers]
                    conn.send_bytes(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))
                except (BrokenPipeError, ConnectionResetError, OSError):
                    self._again.extendleft(reversed(numbers))
                    self._lost(i)
                    break
                self._held[i].extend(numbers)
                if len(numbers) < self.batch:
                    return

    def _collect(self, timeout: float) -> None:
        """Take in every report waiting (after at most ``timeout`` seconds)."""
        from multiprocessing.connection import wait

        busy = [c for i, c in enumerate(self._conns) if self._held[i]]
        if not busy:
            return
        by_conn = {id(c): i for i, c in enumerate(self._conns)}
        for conn in wait(busy, timeout):
            i = by_conn[id(conn)]
            try:
                while conn.poll():
                    for played in pickle.loads(conn.recv_bytes()):
                        self._take(i, played)
            except (EOFError, ConnectionResetError, OSError):
                self._lost(i)

    def _take(self, i: int, played: Played) -> None:
        assert self.shared is not None
        self.shared.take(self.trainer.learner, played.created)
        r = played.result
        held = self._held[i]
        if abs(r.episode) in held:
            held.remove(abs(r.episode))
        if r.episode < 0:
            return
        self._done[r.episode] = r
        s = self.stats
        s.played += 1
        s.cpu_seconds += played.cpu
        s.physics += played.physics
        s.duplicated += played.duplicated

    def _stop_child(self, i: int, conn: Any) -> None:
        """Tell child ``i`` to stop after its episodes; note the rows it created meanwhile."""
        assert self.shared is not None
        try:
            conn.send_bytes(b"")
            stopped = False
            while not stopped:
                if not conn.poll(30):
                    break
                for played in pickle.loads(conn.recv_bytes()):
                    self.shared.take(self.trainer.learner, played.created)
                    self.stats.cpu_seconds += played.cpu  # a child's whole CPU rides on its last report
                    stopped = stopped or played.result.episode == 0
        except (EOFError, OSError, ConnectionResetError):
            pass
        proc = self._procs[i]
        proc.join(5)
        if proc.is_alive():
            proc.kill()
            proc.join(2)
        conn.close()
