"""The learner's side of parallel actors: assign episodes, publish values, apply what comes back.

"rounds" (byte-identical runs for a seed) and "async"; why: docs/architecture.md, "Module notes"."""

from __future__ import annotations

import collections
import dataclasses
import random
import time
from typing import Any, Callable, Protocol

from uarm_tui.learn.actors.messages import ActorSpec, Assignment, Batch, Played, Publication
from uarm_tui.learn.tried_pairs import tried_key
from uarm_tui.learn.config import ASYNC, LearnConfig
from uarm_tui.learn.episode import (
    EpisodeResult, RecordChoice, StepRecord, episode_seed, exploring_positions, exploring_start, record_decision, reset_seed,
)
from uarm_tui.learn.learner import Learner
from uarm_tui.learn.run_state import Progress
from uarm_tui.sim.interface import SharingEnv


class LearnerSide(Protocol):
    """What the driver reads of the run that owns it (a Protocol: the run imports the driver)."""

    env: Any
    learn: LearnConfig
    seed: int
    learner: Learner
    progress: Progress
    layouts: int

POLL_SECONDS = 0.5  # how long async waits for any actor before asking again


@dataclasses.dataclass
class ActorStats:
    """What the benchmark and the status line report about the actors."""

    actors: int
    where: str = "local processes"
    rounds: int = 0
    played: int = 0  # episodes played by actors (some may never be applied: after a stop)
    physics: int = 0  # transitions the actors simulated with physics
    duplicated: int = 0  # simulated by two actors (counted when one's arrive at the other: exact for 2 actors)
    restarts: int = 0
    wait_seconds: float = 0.0  # the learner waiting for actors (to start, then to play)
    busy_seconds: float = 0.0  # the actors' own time, summed
    cpu_seconds: float = 0.0  # the actors' CPU time, summed (busy, less waiting for a core)
    per_actor: list[int] = dataclasses.field(default_factory=list)  # applied episodes by actor

    hogwild: bool = False  # actor-learners on one shared table: no central learner to be busy
    relayed: bool = True  # hogwild: what each simulates is handed to the others (else each simulates its own)
    learner_physics: int = 0  # hogwild: what the run's own process simulated (``physics``: the other processes)

    def report(self, wall: float) -> dict[str, Any]:
        """For ``train --json`` and the summary: the counts, and the learner's share of the wall time."""
        if self.hogwild:
            return {
                "actors": self.actors, "where": self.where, "mode": "hogwild", "played": self.played,
                "applied": list(self.per_actor), "physics": self.physics + self.learner_physics,
                "duplicated_physics": self.duplicated if self.relayed else None,
                "restarts": self.restarts, "cpu_seconds": round(self.cpu_seconds, 3),
                "cpu_ms_per_episode": round(1000 * self.cpu_seconds / self.played, 4) if self.played else None,
            }
        learner = max(0.0, wall - self.wait_seconds)
        return {
            "actors": self.actors, "where": self.where, "handouts": self.rounds, "played": self.played,
            "applied": list(self.per_actor), "physics": self.physics, "duplicated_physics": self.duplicated,
            "restarts": self.restarts, "learner_seconds": round(learner, 3),
            "learner_share": round(learner / wall, 4) if wall > 0 else None,
            "actor_busy_seconds": round(self.busy_seconds, 3), "actor_cpu_seconds": round(self.cpu_seconds, 3),
        }


class ActorDriver:
    """Owned by a :class:`~uarm_tui.learn.run.TrainingRun` whose ``learn.actors`` > 1.
    Actors start on first need and stop with :meth:`close`."""

    def __init__(self, trainer: LearnerSide, pool_factory: Callable[..., Any] | None = None) -> None:
        self.trainer = trainer
        learn = trainer.learn
        self.n = learn.actors
        self.k = learn.publish_every
        self.asynchronous = learn.actor_mode == ASYNC
        self.overlap = False  # rounds: hand out round r + 1 before applying round r (bench_actors measures both)
        self.share_simulated = True  # actors hand each other what they simulate (bench_actors measures without)
        self.share_in_place = True  # on one machine, through one shared transition table (else as pickles: rounds-pickled)
        self.pool_factory = pool_factory
        self.pool: Any = None
        self._table: Any = None  # the learner env's view of a local pool's shared transition table
        self.pending: collections.deque[Played] = collections.deque()
        self.limit = learn.max_episodes  # the last episode number that may be applied
        self.record: RecordChoice | None = None
        self.record_all = False
        self.stats = ActorStats(self.n, per_actor=[0] * self.n)
        # a publication carries what changed (a table's rows), so the changed rows are tracked; else everything
        self._tabular = trainer.learner.values.publishes_changes
        # what each copy lacks: one copy in rounds (every actor holds the same), one per actor in async
        channels = self.n if self.asynchronous else 1
        self._changed: list[set[Any]] = [set() for _ in range(channels)] if self._tabular else []
        self._outbox: list[list[Any]] = [[] for _ in range(channels)]  # simulated transitions the copy lacks
        self._shares_tried = trainer.learner.marks_tried  # a function learner's optimism for untried pairs
        self._tried_out: list[list[Any]] = [[] for _ in range(channels)]  # (actor, pairs) the copy lacks
        self._mirror: Any = None  # rounds: the values as last published
        self._assigned = trainer.progress.episodes  # the last episode number handed out
        self._in_flight = False  # rounds: a round is out
        self._busy: set[int] = set()  # async: actors with a request out
        self._hook: Any = None
        self._inner_hook: Any = None
        # a learner that updates only the rows of the steps it learns from: those are the changed rows
        self._rows_are_steps = trainer.learner.table_is_everything
        self._settles = trainer.learner.settles_when_acted  # does acted() do anything?

    # --- what the trainer calls ------------------------------------------------------
    @property
    def round_done(self) -> bool:
        """Has every episode handed back so far been applied (a Ctrl-C stops here)?"""
        return not self.pending

    def next_result(self, on_step: Callable[[StepRecord], None] | None = None) -> EpisodeResult | None:
        """Apply the next played episode in the learner's order, and return it
        (None: nothing more may be played, the limit is reached)."""
        if not self.pending:
            if self.asynchronous:
                self._async_step()
            else:
                self._round()
        if not self.pending:
            return None
        played = self.pending.popleft()
        r = self._apply(played)
        if on_step is not None and r.steps is not None:
            for s in r.steps:
                on_step(s)
        return r

    def close(self) -> None:
        if self.pool is not None:
            self.stats.restarts = self.pool.restarts
            if self._table is not None:
                self.stats.duplicated += self._table.duplicated
                self.trainer.env.unshare()
                self._table = None
            self.pool.close()
            self.pool = None
        self.pending.clear()
        self._in_flight = False
        self._busy.clear()

    # --- the learner's updates -------------------------------------------------------
    def _watch_updates(self) -> None:
        """Note which rows the learner changes (what the next publication sends),
        keeping any other hook (the debug log) in the chain."""
        agent = self.trainer.learner
        if not self._tabular or self._rows_are_steps or agent.update_hook is self._hook and self._hook is not None:
            return
        self._inner_hook = agent.update_hook
        changed = self._changed

        def hook(obs: int, *rest: Any) -> None:
            for c in changed:
                c.add(obs)
            if self._inner_hook is not None:
                self._inner_hook(obs, *rest)

        self._hook = agent.update_hook = hook

    def _apply(self, played: Played) -> EpisodeResult:
        trainer = self.trainer
        k = trainer.progress.episodes + 1
        r = played.result
        numbered = played.assignment.seed == episode_seed(trainer.seed, k)
        if r.episode != k or numbered:  # async: numbered in the order applied; rng only when not the episode's own
            r = dataclasses.replace(r, episode=k, rng=None if numbered else r.rng)
        self._watch_updates()
        agent = trainer.learner
        agent.begin_episode()
        agent.take_episode(played.assignment.epsilon, random.Random(played.assignment.seed + ":learner"))
        learn = agent.learn
        if self._settles:
            acted = agent.acted
            for obs, action, reward, next_obs, terminated in played.transitions:
                acted(obs, action)
                learn(obs, action, reward, next_obs, terminated)
        else:
            for obs, action, reward, next_obs, terminated in played.transitions:
                learn(obs, action, reward, next_obs, terminated)
        if self._tabular and self._rows_are_steps:
            rows = {t[0] for t in played.transitions}
            for c in self._changed:
                c.update(rows)
        if r.actor is not None:
            self.stats.per_actor[r.actor] += 1
            if self._shares_tried:
                pairs = [(tried_key(t[0]), t[1]) for t in played.transitions]
                for j, out in enumerate(self._tried_out):
                    if j != r.actor or not self.asynchronous:
                        out.append((r.actor, pairs))
        return r

    # --- handing out and collecting --------------------------------------------------
    def _assignment(self, episode: int, actor: int, seed: str) -> Assignment:
        t = self.trainer
        record = True if self.record_all else record_decision(self.record, episode)
        numbered = seed == episode_seed(t.seed, episode)
        return Assignment(
            episode, t.learn.actor_epsilon_for(episode, actor), seed,
            None if t.layouts == 1 else (reset_seed(t.seed, episode) if numbered else _seed_int(seed)),
            exploring_start(t.seed, episode, t.learn.exploring_starts, exploring_positions(t.env, t.learn)) if numbered
            else _exploring_start(seed, t.learn.exploring_starts, exploring_positions(t.env, t.learn)),
            record,
        )

    def _publication(self, channel: int) -> bytes:
        """The next publication for a copy, pickled (once for every actor of a round)."""
        import pickle

        values = self.trainer.learner.values
        if self._tabular:
            changed = self._changed[channel]
            payload = values.published(changed) if changed else None
            changed.clear()
        else:
            payload = values.published(None)
        out, self._outbox[channel] = self._outbox[channel], []
        tried, self._tried_out[channel] = self._tried_out[channel], []
        if self._mirror is not None and not self.asynchronous and payload is not None:
            self._mirror.receive(payload)
        return pickle.dumps(Publication(payload, out, tried), protocol=pickle.HIGHEST_PROTOCOL)

    def _start_pool(self) -> None:
        t = self.trainer
        table_bytes = t.env.shared_table_bytes(self.n + 1) if self.share_in_place and isinstance(t.env, SharingEnv) else 0
        specs = [ActorSpec(t.env.scene, t.learn, t.learner.name, t.seed, i, self.share_simulated, table_bytes) for i in range(self.n)]
        values = t.learner.values
        self._mirror = values.copy()
        for c in self._changed:
            c.clear()
        if self.pool_factory is None:
            from uarm_tui.learn.actors.local import LocalActors

            self.pool_factory = LocalActors
        started = time.perf_counter()
        self.pool = self.pool_factory(specs, self._full)
        if self.pool.table is not None and isinstance(t.env, SharingEnv):  # the learner's greedy checks read it too
            self._table = t.env.share_through(memoryview(self.pool.table.map), self.n, self.n + 1)
        self.stats.wait_seconds += time.perf_counter() - started  # starting them is waiting too
        self.stats.where = self.pool.where or "local processes"

    def _full(self) -> Any:
        """What a (re)started actor starts from: the values it would hold now."""
        source = self.trainer.learner.values if self.asynchronous or self._mirror is None else self._mirror
        return source.published(None)

    def _take(self, batch: Batch) -> None:
        """Note a batch's simulated transitions: the learner's cache, and every other actor's next publication."""
        s = self.stats
        s.played += len(batch.played)
        s.physics += batch.physics
        s.busy_seconds += batch.busy
        s.cpu_seconds += batch.cpu
        s.duplicated += batch.duplicated
        if batch.simulated:
            for j, out in enumerate(self._outbox):
                if j != batch.actor or not self.asynchronous:
                    out.append((batch.actor, batch.simulated))

    def _dispatch_round(self) -> None:
        from uarm_tui.learn.actors.host import request

        if self.pool is None:
            self._start_pool()
        first = self._assigned + 1
        last = min(self.limit, self._assigned + self.n * self.k)
        if first > last:
            self._in_flight = False
            return
        t = self.trainer
        publication = self._publication(0)
        self._round_actors = []
        for i in range(self.n):
            lo = first + i * self.k
            hi = min(last, lo + self.k - 1)
            if lo > hi:
                break
            assignments = [self._assignment(e, i, episode_seed(t.seed, e)) for e in range(lo, hi + 1)]
            self.pool.submit(i, request(publication, assignments))
            self._round_actors.append(i)
        self._assigned = last
        self._in_flight = True
        self.stats.rounds += 1

    def _round(self) -> None:
        if not self._in_flight:
            self._dispatch_round()
        if not self._in_flight:
            return
        waited = time.perf_counter()
        batches = [self.pool.collect(i) for i in self._round_actors]
        self.stats.wait_seconds += time.perf_counter() - waited
        self._in_flight = False
        for b in batches:
            self._take(b)
        if self.overlap:
            self._dispatch_round()
        for b in batches:
            self.pending.extend(b.played)

    def _async_step(self) -> None:
        from uarm_tui.learn.actors.host import request

        if self.pool is None:
            self._start_pool()
        t = self.trainer
        for i in range(self.n):
            if i not in self._busy and self._assigned < self.limit:
                count = min(self.k, self.limit - self._assigned)
                assignments = []
                for _ in range(count):
                    self._assigned += 1  # counts on from a resumed table's episodes: a resume never repeats a seed
                    assignments.append(self._assignment(self._assigned, i, f"uarm-tui:{t.seed}:actor{i}:{self._assigned}"))
                self.pool.submit(i, request(self._publication(i), assignments))
                self._busy.add(i)
        if not self._busy:
            return
        waited = time.perf_counter()
        ready: list[int] = []
        while not ready:
            ready = self.pool.ready(POLL_SECONDS)
        self.stats.wait_seconds += time.perf_counter() - waited
        i = ready[0]
        batch = self.pool.collect(i)
        self._busy.discard(i)
        self._take(batch)
        self.stats.rounds += 1
        self.pending.extend(batch.played)


def _seed_int(seed: str) -> int:
    import hashlib

    return int.from_bytes(hashlib.sha256(f"{seed}:reset".encode()).digest()[:8], "little")


def _exploring_start(seed: str, share: float, starts: Any) -> tuple[int, int, int] | None:
    if share <= 0.0 or not starts:
        return None
    rng = random.Random(f"{seed}:start")
    return starts[rng.randrange(len(starts))] if rng.random() < share else None
