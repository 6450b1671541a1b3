"""The one declared seam between a learner and everything that drives or reads it.

The loop, the actors, storage and the readers use only what :class:`Learner` names
(docs/architecture.md, "The learner seam"); :class:`LearnerBase` gives the defaults."""

from __future__ import annotations

import random
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Callable, Optional, Protocol

if TYPE_CHECKING:
    from uarm_tui.learn.values import SharedValues

# called as (obs, action, old, new, reward, next_obs, terminated) after every update of a table
UpdateHook = Callable[[int, int, float, float, float, int, bool], None]


class Learner(Protocol):
    """What a training loop, the actors, storage and the readers need from a learner.

    ``values`` is what every reader outside the learner reads; ``greedy`` is the test
    policy (``values.greedy_action``). ``choose(values, epsilon, rng)`` is ``act``'s
    choice where the values are ``values`` (``replay --verify``), right only when
    ``choices_replayable``. ``behaviour_epsilon(epsilon)`` is the share of random
    actions ``act`` really takes in an episode scheduled at ``epsilon``."""

    name: str
    choices_replayable: bool
    update_hook: Optional[UpdateHook]

    @property
    def values(self) -> "SharedValues": ...

    # --- capabilities (declared, never probed) -----------------------------------------
    @property
    def table_is_everything(self) -> bool:
        """Its values are all it knows, and a step changes only its own observation's
        row: an actor may learn on its copy as it plays, and the changed rows are the
        rows of the steps learnt from."""
        ...

    @property
    def settles_when_acted(self) -> bool:
        """``acted`` does something (an on-policy update waiting for the next action):
        whoever replays an actor's steps must call it before each ``learn``."""
        ...

    @property
    def marks_tried(self) -> bool:
        """It keeps a memory of the pairs tried (the untried-first optimism), which
        parallel actors share through ``note_tried`` and ``tried_elsewhere``."""
        ...

    # --- the training loop's calls ---------------------------------------------------------
    def attach_env(self, env: Any) -> None:
        """The environment it will learn in (``make_agent`` calls it; a greedy player may
        never hear of one): what it may read of it beyond observations, once, at the start."""
        ...

    def begin_episode(self) -> None: ...

    def flush(self) -> None: ...

    def act(self, obs: Any, epsilon: float, rng: random.Random) -> tuple[int, bool]: ...

    def choose(self, values: Sequence[float], epsilon: float, rng: random.Random) -> tuple[int, bool]: ...

    def behaviour_epsilon(self, epsilon: float) -> float: ...

    def greedy(self, obs: Any) -> int: ...

    def learn(self, obs: Any, action: int, reward: float, next_obs: Any, terminated: bool) -> None: ...

    # --- the actors' calls -----------------------------------------------------------------
    def take_episode(self, epsilon: float, rng: random.Random) -> None:
        """The next ``learn`` calls belong to an episode an actor played at ``epsilon``;
        ``rng`` is for the learner's own draws."""
        ...

    def acted(self, obs: Any, action: int) -> None:
        """An actor took ``action`` in ``obs`` (called before that step's ``learn``)."""
        ...

    def note_tried(self, obs: Any, action: int) -> None:
        """This process tried ``action`` in ``obs`` (an actor acting on its copy)."""
        ...

    def tried_elsewhere(self, pairs: "Sequence[tuple[bytes, int]]") -> None:
        """Pairs another actor tried (``(tried_key(obs), action)``)."""
        ...


class LearnerBase:
    """The defaults of :class:`Learner` for a learner that has nothing to do there."""

    name = ""
    default_bonus = 0.0  # the exploration bonus when [learn] exploration_bonus is unset (the planners': 1)
    table_is_everything = False
    settles_when_acted = False
    marks_tried = False

    def __init__(self) -> None:
        self.update_hook: Optional[UpdateHook] = None
        self.epsilon = 0.0  # of the episode being played (on-policy targets need it)
        self._rng = random.Random(f"uarm-tui:{self.name}")  # until act() hands over the episode's

    def attach_env(self, env: Any) -> None:
        """Nothing to read of the environment beyond its observations."""

    def begin_episode(self) -> None:
        """Called before every episode: finishes anything the last one left open."""
        self.flush()

    def flush(self) -> None:
        """Apply any deferred update (only on-policy learners defer); call before saving."""

    def take_episode(self, epsilon: float, rng: random.Random) -> None:
        self.epsilon = epsilon
        self._rng = rng

    def acted(self, obs: Any, action: int) -> None:
        """Nothing waits for the next action (``settles_when_acted`` is False)."""

    def note_tried(self, obs: Any, action: int) -> None:
        """No memory of tried pairs (``marks_tried`` is False)."""

    def tried_elsewhere(self, pairs: "Sequence[tuple[bytes, int]]") -> None:
        """No memory of tried pairs (``marks_tried`` is False)."""
