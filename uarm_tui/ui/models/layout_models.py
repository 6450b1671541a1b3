"""The model a frame's state codes speak in: the env's, or a uniform scene's drawn
layout's own (issue 33), so the heatmap reads a drawn episode's values at the
features that episode saw."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

from uarm_tui.replay.schema import DRAWN

if TYPE_CHECKING:
    from uarm_tui.sim.factory import PickPlaceEnv


def drawn(layout: dict[str, Any] | None) -> bool:
    """Is ``layout`` one drawn for a uniform scene's training episode (index -1)?"""
    return layout is not None and layout["index"] == DRAWN


class LayoutModels:
    """``of(layout)``: the model whose state codes a frame of ``layout`` speaks in, and
    its ``observe``: the env's, or for a drawn layout a one-layout model of its own
    (sharing the env's lattice and physics, as the episode's was), kept for the
    latest layout. Built from the frame's layout, never from the env's episode: the
    pick-from map resets the env into check layouts between episodes."""

    def __init__(self, env: "PickPlaceEnv") -> None:
        self.env = env
        self._key: tuple | None = None
        self._latest: tuple[Any, Callable[[int], Any]] | None = None

    def of(self, layout: dict[str, Any] | None) -> tuple[Any, Callable[[int], Any]]:
        env = self.env
        if layout is None or not drawn(layout):
            return env.model, env.observe
        key = (tuple(layout["object"]), tuple(layout["bin"]))
        if key != self._key or self._latest is None:
            self._key, self._latest = key, _drawn_model(env, *key)
        return self._latest

    def start(self, layout: dict[str, Any]) -> int:
        """The start state code of a drawn ``layout`` in its own model."""
        model = self.of(layout)[0]
        return model.codec.encode(model.start_state_of(0))


def _drawn_model(env: "PickPlaceEnv", obj: tuple, bin_xy: tuple) -> tuple[Any, Callable[[int], Any]]:
    from uarm_tui.sim.factory import layout_env

    own = layout_env(env.model, obj, bin_xy)  # features as the episode's own (sim/uniform_episode.py)
    return own.model, own.observe
