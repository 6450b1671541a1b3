"""``train --ray [ADDRESS]``: where a run's actors run (refused without actors, or without Ray)."""

from __future__ import annotations

from typing import Any

from uarm_tui.errors import UarmError


def host_actors(run_: Any, ray: str | None) -> None:
    """The run's actors (``run_``: a ``learn.run.TrainingRun``) become Ray actors; ``None``: they stay local."""
    if ray is None:
        return
    if run_.learn.actor_mode == "hogwild":  # actor-learners around a parameter server (--actors 1 too)
        from uarm_tui.learn.actors.ray_hogwild import host_on_ray

        host_on_ray(run_, ray)
        return
    if run_.learn.actors < 2:
        raise UarmError("--ray runs the actors on Ray: give --actors 2 or more (or [learn] actors)")
    from uarm_tui.learn.actors.ray_actors import ray_pool

    run_.host_actors(ray_pool(ray))
