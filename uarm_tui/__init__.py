"""uarm-tui: a simulated uArm learns pick-and-place by tabular Q-learning.

Importing the package registers the Gymnasium environment ``uarm_tui/PickPlace-v0``.
"""

__version__ = "0.1.0"

ENV_ID = "uarm_tui/PickPlace-v0"


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="uarm_tui.sim.env:PickPlaceEnv", max_episode_steps=None)


_register()
