"""The simulator: scene config, Pymunk physics, reward rules and the Gymnasium env.

Imports nothing from ``uarm_tui.learn`` or ``uarm_tui.ui``. The names below are
loaded on first use (PEP 562), so that importing a light submodule such as
``uarm_tui.sim.interface`` or ``uarm_tui.sim.config`` does not load Pymunk.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "SceneConfig": "config",
    "load_scene": "factory",
    "make_env": "factory",
    "PickPlaceEnv": "env",
    "SceneModel": "model",
    "Transition": "model",
    "RULES": "rules",
    "Rule": "rules",
    "ArmState": "state",
    "Layout": "layouts",
    "enumerate_layouts": "layouts",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'uarm_tui.sim' has no attribute {name!r}")
    return getattr(importlib.import_module(f"uarm_tui.sim.{module}"), name)
