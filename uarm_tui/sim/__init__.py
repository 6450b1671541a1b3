"""The simulator: scene config, Pymunk physics, reward rules and the Gymnasium env.

Imports nothing from ``uarm_tui.learn`` or ``uarm_tui.ui``.
"""

from uarm_tui.sim.config import SceneConfig, load_scene
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel, Transition
from uarm_tui.sim.rules import RULES, Rule
from uarm_tui.sim.state import ArmState

__all__ = ["ArmState", "PickPlaceEnv", "RULES", "Rule", "SceneConfig", "SceneModel", "Transition", "load_scene"]
