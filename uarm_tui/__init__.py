"""uarm-tui: a simulated uArm learns pick-and-place by tabular Q-learning.

Importing the package registers the Gymnasium environment ``uarm_tui/PickPlace-v0``.
Gymnasium (and numpy behind it) take about 0.15 s to import, which would make
``uarm-tui --help`` slow, so the registration happens the moment gymnasium's
registry is imported: at once if it already is, otherwise by a one-shot import
hook. Either way ``gymnasium.make("uarm_tui/PickPlace-v0")`` works after
``import uarm_tui``.
"""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType
from typing import Any

__version__ = "0.1.0"

ENV_ID = "uarm_tui/PickPlace-v0"
_REGISTRY = "gymnasium.envs.registration"


def _register(registration: ModuleType) -> None:
    if ENV_ID not in registration.registry:
        registration.register(id=ENV_ID, entry_point="uarm_tui.sim.env:PickPlaceEnv")


class _RegisterWhenGymnasiumLoads:
    """A meta-path finder that only wraps the loading of gymnasium's registry."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
        if name != _REGISTRY:
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None:
            load = spec.loader.exec_module

            def exec_module(module: ModuleType) -> None:
                load(module)
                _register(module)

            spec.loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


if _REGISTRY in sys.modules:
    _register(sys.modules[_REGISTRY])
else:
    sys.meta_path.insert(0, _RegisterWhenGymnasiumLoads())
