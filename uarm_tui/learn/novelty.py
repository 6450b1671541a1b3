"""What the untried-pairs optimism counts as one state (``[learn.network] novelty``).

``"state"``: the exact state; ``"egocentric"``: what the gripper sees, as the simulator's own view says;
``"local"``: that view with the object seen within ``LOCAL_REACH`` steps (docs/learners.md)."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from uarm_tui.learn.network_config import EGOCENTRIC, LOCAL, LOCAL_REACH, STATE
from uarm_tui.sim.interface import LearningEnv


KNOWN_KEYS = 1 << 16  # states whose key is remembered (about 20 MB at most; a miss costs microseconds)


def state_key(obs: Any) -> bytes:
    """The exact state: the vector's float32 bytes (equal bytes, the same state)."""
    return np.asarray(obs, dtype=np.float32).tobytes()


def egocentric_key(env: LearningEnv, reach: int | None = None) -> Callable[[Any], bytes]:
    """What the gripper sees of the state ``obs`` names, as bytes: ``env.seen_from_gripper``
    (the egocentric view's digits, the scene's ``bin_sight``; the object within ``reach``
    steps), remembered per state."""
    known: dict[bytes, bytes] = {}  # a memo: bounded (a continuous scene's states never repeat)

    def key(obs: Any) -> bytes:
        exact = state_key(obs)
        k = known.get(exact)
        if k is None:
            if len(known) >= KNOWN_KEYS:
                known.clear()  # the keys are a function of the state: forgetting costs only time
            k = known[exact] = np.array(env.seen_from_gripper(obs, reach), dtype=np.int64).tobytes()
        return k

    return key


def _needs_env(obs: Any) -> bytes:
    raise RuntimeError('novelty = "egocentric" reads the environment: build the learner with make_agent(..., env)')


def novelty_key(kind: str, env: LearningEnv | None) -> Callable[[Any], bytes]:
    """The key function for ``[learn.network] novelty = kind`` in ``env`` (None: not known yet)."""
    if kind == STATE:
        return state_key
    if kind in (EGOCENTRIC, LOCAL):
        return _needs_env if env is None else egocentric_key(env, LOCAL_REACH if kind == LOCAL else None)
    raise ValueError(f"unknown novelty {kind!r}")
