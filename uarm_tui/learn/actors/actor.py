"""One actor: its own simulator and a copy of the learner's values, playing what it is assigned.

Independent of how it is hosted (a local process or a Ray actor). Acting reads
only the copy; nothing is learnt here. A learner whose choices depend on more
than its values (the count-based bonus of dyna-q and prioritized-sweeping) is
refused before any actor starts (:func:`check_actors`). A function learner's
optimism for untried pairs counts the pairs this actor tried.
"""

from __future__ import annotations

import dataclasses
import pickle
import random
import time
from typing import Any

from uarm_tui.errors import UarmError
from uarm_tui.learn.actors.messages import ActorSpec, Assignment, Batch, Played, Publication
from uarm_tui.learn.agents import FunctionAgent, make_agent
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import run_episode
from uarm_tui.sim.factory import make_env
from uarm_tui.sim.interface import SharingEnv


def check_actors(agent: str, learn: LearnConfig) -> None:
    """Refuse, in one line, a learner that actors cannot play for."""
    if learn.actors > 1 and learn.bonus_for(agent) > 0:
        raise UarmError(
            f"--actors {learn.actors}: {agent} explores by a count-based bonus over what the learner itself tried, "
            "which actors cannot see; set [learn] exploration_bonus = 0 to use actors with it"
        )


class Actor:
    def __init__(self, spec: ActorSpec, values: Any) -> None:
        self.index = spec.index
        self.env = make_env(spec.scene)
        if isinstance(self.env, SharingEnv):
            self.env.share_simulated()
        self.agent = make_agent(spec.agent, None, spec.learn, self.env, spec.seed)
        self.agent.values.receive(values)  # type: ignore[attr-defined]
        self._marks_tried = isinstance(self.agent, FunctionAgent) and spec.learn.network.untried_first
        # a learner whose table is all it knows also learns on its own copy as it plays, as the serial run
        # does (the learner's rows replace these at the next publication); the others act on the copy alone
        self._learns = bool(getattr(self.agent, "table_is_everything", False))
        # what that learning overwrote, put back before the next request: each request plays on the values
        # published with it and its own learning only, so an actor started again plays it the same
        self._local: dict[tuple[Any, int], float] = {}
        if self._learns:
            self.agent.update_hook = lambda obs, action, old, *rest: self._local.setdefault((obs, action), old)

    def serve(self, publication: Publication | None, assignments: list[Assignment]) -> Batch:
        """Take in the publication, then play the assignments in order."""
        started = time.perf_counter()
        env = self.env
        sharing = isinstance(env, SharingEnv)
        duplicated = 0
        if self._local:
            rows = self.agent.values.rows  # type: ignore[attr-defined]
            for (obs, action), old in self._local.items():
                rows[obs][action] = old
            self._local.clear()
        if publication is not None:
            if publication.values is not None:
                self.agent.values.receive(publication.values)  # type: ignore[attr-defined]
            if sharing:
                for source, blob in publication.simulated:
                    if source == self.index:
                        continue
                    entries = pickle.loads(blob)
                    duplicated += len(entries) - env.add_simulated(entries)
        physics_before = env.simulated_count if sharing else 0
        played = [self.play(a) for a in assignments]
        if self._learns:
            self.agent.flush()  # a deferred update (SARSA's after a truncation) ends with the request: put back next time
        fresh = env.take_simulated() if sharing else []
        return Batch(
            self.index, played, pickle.dumps(fresh, protocol=pickle.HIGHEST_PROTOCOL) if fresh else b"",
            (env.simulated_count - physics_before) if sharing else 0, time.perf_counter() - started, duplicated,
        )

    def play(self, a: Assignment) -> Played:
        transitions: list[tuple[Any, int, float, Any, bool]] = []
        agent = self.agent
        if self._marks_tried:
            def heard(obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
                agent.note_tried(obs, action)  # type: ignore[attr-defined]
                transitions.append((obs, action, reward, next_obs, terminated))
        else:
            def heard(obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None:
                transitions.append((obs, action, reward, next_obs, terminated))
        r = run_episode(
            self.env, agent, a.episode, a.epsilon, random.Random(a.seed), learn=self._learns, record=a.record,
            reset_seed=a.reset_seed, gripper=a.gripper, on_transition=heard,
        )
        steps = tuple(r.steps) if r.steps is not None else None  # built here: the learner's env need not rebuild them
        return Played(a, dataclasses.replace(r, steps=steps, actor=self.index, rng=a.seed), transitions)
