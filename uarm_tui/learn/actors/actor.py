"""One actor: its own simulator and a copy of the learner's values, playing what it is assigned.

However hosted (a local process or a Ray actor); acting reads only the copy (docs/architecture.md, "Module notes")."""

from __future__ import annotations

import dataclasses
import pickle
import random
import time
from typing import Any

from uarm_tui.errors import UarmError
from uarm_tui.learn.actors.messages import ActorSpec, Assignment, Batch, Played, Publication, Restore
from uarm_tui.learn.agents import hogwild_learners, learner_entry, make_agent
from uarm_tui.learn.tried_pairs import tried_key
from uarm_tui.learn.config import HOGWILD, LearnConfig
from uarm_tui.learn.episode import run_episode, steps_to_send
from uarm_tui.sim.factory import make_env
from uarm_tui.sim.interface import SharingEnv


def check_actors(agent: str, learn: LearnConfig) -> None:
    """Refuse, in one line, a learner that actors cannot play for (the registry says which can go hogwild)."""
    entry = learner_entry(agent)
    if learn.actor_mode == HOGWILD and entry.hogwild is None:
        takes = ", ".join(hogwild_learners())
        raise UarmError(
            f'actor_mode = "hogwild" (--hogwild): {agent} keeps more than its values (a second table, a model, '
            f"or a linear function's weights outside torch), which its actor-learners cannot share; it takes {takes}, "
            'or use actor_mode = "rounds" or "async" with it'
        )
    if (learn.actors > 1 or learn.actor_mode == HOGWILD) and learn.bonus_for(entry.cls.default_bonus) > 0:
        raise UarmError(
            f"--actors {learn.actors}: {agent} explores by a count-based bonus over what the learner itself tried, "
            "which actors cannot see; set [learn] exploration_bonus = 0 to use actors with it"
        )
    if learn.actors > 1 and learn.actor_mode != HOGWILD and entry.features and learn.network.guide > 0:
        raise UarmError(
            f"--actors {learn.actors}: {agent} explores by a guide table learnt from what the learner itself "
            "played, which actors cannot see; set [learn.network] guide = 0 to use actors with it"
        )


class Actor:
    def __init__(self, spec: ActorSpec, values: Any, restore: Restore | None = None, table: memoryview | None = None) -> None:
        spec.register_learner()
        self.index = spec.index
        self.env = make_env(spec.scene)
        # the environment's SharingEnv side, if it has one: what it simulated is counted, and either read
        # and written in place in a shared transition table (``table``: one machine; the learner's env is
        # the last writer) or, with share_simulated, handed to the other actors as pickles
        self.counter: SharingEnv | None = self.env if isinstance(self.env, SharingEnv) else None
        self.sharer: SharingEnv | None = self.counter if spec.share_simulated else None
        self.table: Any = None
        if table is not None and self.counter is not None:
            self.table = self.counter.share_through(table, spec.index, spec.learn.actors + 1)
        if self.sharer is not None:
            self.sharer.share_simulated()
        self.agent = make_agent(spec.agent, None, spec.learn, self.env, spec.seed)
        self.agent.values.receive(values)
        self._marks_tried = self.agent.marks_tried
        self._tried: set[tuple[bytes, int]] = set()  # the pairs tried so far (what Batch.tried reports the new ones of)
        if restore is not None:  # a restart: the copy as it was lost
            if restore.own is not None:
                self.agent.values.receive(restore.own)
            if restore.tried:
                self.agent.tried_elsewhere(restore.tried)
                self._tried.update(restore.tried)
        # a learner whose table is all it knows also learns on its own copy as it plays, as the serial run
        # does (the learner's rows replace these at the next publication); the others act on the copy alone
        self._learns = self.agent.table_is_everything

    def serve(self, publication: Publication | None, assignments: list[Assignment]) -> Batch:
        """Take in the publication, then play the assignments in order."""
        started, cpu = time.perf_counter(), time.process_time()
        sharer, counter = self.sharer, self.counter
        duplicated = 0
        heard_of: list[tuple[bytes, int]] = []  # pairs others tried, new here (a restart needs them too)
        if publication is not None:
            if publication.values is not None:
                self.agent.values.receive(publication.values)
            if self._marks_tried:
                for source, pairs in publication.tried:
                    if source != self.index:
                        heard_of.extend(p for p in pairs if p not in self._tried)
                        self._tried.update(pairs)
                self.agent.tried_elsewhere(heard_of)
            if sharer is not None:
                for source, blob in publication.simulated:
                    if source == self.index:
                        continue
                    entries = pickle.loads(blob)
                    duplicated += len(entries) - sharer.add_simulated(entries)
        physics_before = counter.simulated_count if counter is not None else 0
        twice = self.table.duplicated if self.table is not None else 0
        played = [self.play(a) for a in assignments]
        if self.table is not None:
            duplicated += self.table.duplicated - twice
        if self._learns:
            self.agent.flush()  # a deferred update (SARSA's after a truncation) ends with the request, in its rows
        fresh = sharer.take_simulated() if sharer is not None else []
        own = None
        if self._learns:  # the rows its own learning changed: the next publication replaces them all
            rows = {t[0] for p in played for t in p.transitions}
            own = self.agent.values.published(rows) if rows else None
        return Batch(
            self.index, played, pickle.dumps(fresh, protocol=pickle.HIGHEST_PROTOCOL) if fresh else b"",
            (counter.simulated_count - physics_before) if counter is not None else 0, time.perf_counter() - started, duplicated, own,
            (*heard_of, *self._newly_tried(played)) if self._marks_tried else (), time.process_time() - cpu,
        )

    def _newly_tried(self, played: list[Played]) -> tuple[tuple[bytes, int], ...]:
        """The pairs this actor tried for the first time in ``played`` (as tried_key, action)."""
        new = []
        for p in played:
            for obs, action, *_ in p.transitions:
                key = (tried_key(obs), action)
                if key not in self._tried:
                    self._tried.add(key)
                    new.append(key)
        return tuple(new)

    def play(self, a: Assignment) -> Played:
        transitions: list[tuple[Any, int, float, Any, bool]] = []
        agent = self.agent
        if self._marks_tried:
            def heard(obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
                agent.note_tried(obs, action)
                transitions.append((obs, action, reward, next_obs, terminated))
        else:
            def heard(obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
                transitions.append((obs, action, reward, next_obs, terminated))
        r = run_episode(
            self.env, agent, a.episode, a.epsilon, random.Random(a.seed), learn=self._learns, record=a.record,
            reset_seed=a.reset_seed, gripper=a.gripper, on_transition=heard,
        )
        steps = steps_to_send(r, a.record)  # built here, and only those that are kept
        return Played(a, dataclasses.replace(r, steps=steps, actor=self.index, rng=a.seed), transitions)
