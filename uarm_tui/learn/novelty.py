"""What the untried-pairs optimism counts as one state (``[learn.network] novelty``).

The function learners value a pair never tried "in its state" at ``q_init``
(:mod:`uarm_tui.learn.agents.function_base`). With ``"state"`` that state is the
exact one (the feature vector's bytes): on a scene of many layouts every layout
is explored afresh, as an absolute table explores it. With ``"egocentric"`` it is
what the gripper sees, the digits of the egocentric view read off the feature
vector: the object's offset, the bin's offset (before the grasp only within
:data:`SIGHT` steps, as ``bin_sight = 3``), the height, which faces of the active
space the gripper is on, the grip and the object's place. A pair tried in one
layout is then tried in every layout that looks the same from the gripper, and
exploration covers what the egocentric table covers. Only exploration reads
this key: the network still learns from, and acts on, every feature.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from uarm_tui.learn.network_config import EGOCENTRIC, STATE
from uarm_tui.sim.interface import FEATURE_NAMES, TERMINAL_PLACES

SIGHT = 3  # lattice steps within which a bin is seen before the grasp
_AT = {name: i for i, name in enumerate(FEATURE_NAMES)}
_SEEN = np.array([_AT[n] for n in (
    "gripper_z", "engaged", "standing", "held", *(str(p) for p in TERMINAL_PLACES),
    "grasped_before", "grasp_level", "object_dx", "object_dy", "object_dz",
)])
_BIN = np.array([_AT["bin_dx"], _AT["bin_dy"]])
_X, _Y, _STANDING = _AT["gripper_x"], _AT["gripper_y"], _AT["standing"]
_FAR = SIGHT / (1.0 + SIGHT) + 1e-6  # an offset d is scaled as d / (1 + |d|)
_OUT_OF_SIGHT = np.array([2.0, 2.0], dtype=np.float32)  # outside every scaled offset's range


def state_key(obs: Any) -> bytes:
    """The exact state: the vector's float32 bytes (equal bytes, the same state)."""
    return np.asarray(obs, dtype=np.float32).tobytes()


def egocentric_key(obs: Any) -> bytes:
    """What the gripper sees of the state ``obs`` names, as bytes."""
    x = np.asarray(obs, dtype=np.float32)
    bin_offset = x[_BIN]
    if x[_STANDING] == 1.0 and np.abs(bin_offset).max() > _FAR:
        bin_offset = _OUT_OF_SIGHT
    faces = np.array([x[_X] == -1.0, x[_X] == 1.0, x[_Y] == -1.0, x[_Y] == 1.0], dtype=np.float32)
    return np.concatenate([x[_SEEN], bin_offset, faces]).tobytes()


def novelty_key(kind: str) -> Callable[[Any], bytes]:
    """The key function for ``[learn.network] novelty = kind``."""
    return {STATE: state_key, EGOCENTRIC: egocentric_key}[kind]
