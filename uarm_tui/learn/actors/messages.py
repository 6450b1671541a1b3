"""What the learner and its actors hand each other (plain, picklable data)."""

from __future__ import annotations

import dataclasses
from typing import Any

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import EpisodeResult


@dataclasses.dataclass(frozen=True)
class ActorSpec:
    """What an actor needs to start: the scene, the settings, the learner's name,
    the run seed and its own index. ``learner`` is the learner's registry entry, filled
    in here: an actor's process registers it, so a learner registered at run time (the
    tests' toy) is known there too."""

    scene: Any  # a SceneConfig
    learn: LearnConfig
    agent: str
    seed: int
    index: int
    share_simulated: bool = True  # hand what it simulates to the others (bench_actors measures without)
    # on one machine: the size of the shared transition table they are handed in place of pickles (0: none)
    table_bytes: int = 0
    learner: Any = None  # the registry's LearnerEntry for ``agent``

    def __post_init__(self) -> None:
        if self.learner is None:
            from uarm_tui.learn.agents import learner_entry

            object.__setattr__(self, "learner", learner_entry(self.agent))

    def register_learner(self) -> None:
        """Make this process's registry know the learner (a no-op where it already does)."""
        from uarm_tui.learn.agents import register_learner

        register_learner(self.learner)


@dataclasses.dataclass(frozen=True)
class Assignment:
    """One episode to play: its number (the learner's, in rounds), exploration rate
    and generators' seeds, where it starts, and whether to keep its step records."""

    episode: int
    epsilon: float
    seed: str  # the episode generator's seed (random.Random)
    reset_seed: int | None  # the start layout's draw (None: a fixed scene)
    gripper: tuple[int, int, int] | None  # an exploring start, or None
    record: bool | str  # keep its step records: True, False, or episode.RECORD_IF_SUCCESS


@dataclasses.dataclass(frozen=True)
class Publication:
    """Fresh values for an actor's copy (``values``: a payload of
    :meth:`~uarm_tui.learn.values.PublishedValues.published`, or None) and
    transitions other actors simulated (for its cache)."""

    values: Any
    simulated: list[tuple[int, bytes]]  # (actor, its pickled SharingEnv entries), passed on unopened
    # a function learner's optimism for untried pairs: (actor, [(observation bytes, action)]) others tried
    tried: list[tuple[int, list[tuple[bytes, int]]]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass(frozen=True)
class Played:
    """One played episode: its result (step records built, if recorded) and its
    transitions ``(obs, action, reward, next_obs, terminated)``, in order."""

    assignment: Assignment
    result: EpisodeResult
    transitions: list[tuple[Any, int, float, Any, bool]]


@dataclasses.dataclass(frozen=True)
class Batch:
    """An actor's reply: its episodes in the order played, the transitions it
    simulated meanwhile (pickled: the learner passes them on unopened), how many
    that was, its busy seconds, and how many of the transitions that arrived with
    the request it had simulated already (duplicated physics). ``own`` and ``tried``:
    what its copy now holds beyond the learner's values (see :class:`Restore`)."""

    actor: int
    played: list[Played]
    simulated: bytes
    physics: int
    busy: float
    duplicated: int
    own: Any = None  # the rows its own learning changed meanwhile (a payload of ``published``), or None
    tried: tuple[tuple[bytes, int], ...] = ()  # (tried_key, action) pairs it tried, or heard of, for the first time meanwhile
    cpu: float = 0.0  # its CPU seconds for this batch (busy is wall time, which includes waiting for a core)


class Restore:
    """What a restarted actor needs beyond the learner's values for its copy to be the
    one that was lost (so that a kill changes nothing): the rows its own learning
    changed in its last batch (every older one the learner has published since), and
    every pair it has tried (the untried-first optimism of a function learner).
    A pool keeps one per actor and :meth:`take` s each reply."""

    def __init__(self) -> None:
        self.own: Any = None
        self.tried: list[tuple[bytes, int]] = []  # (tried_key, action): bounded by the pairs the actor can see

    def take(self, batch: Batch) -> None:
        self.own = batch.own
        self.tried.extend(batch.tried)
