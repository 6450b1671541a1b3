"""A uniform scene's training episode: a layout drawn anew, played in its own model.

Every state of an episode is the lattice state plus the episode's continuous
layout, so the episode runs in a one-layout :class:`SceneModel` of the drawn
pair (``SceneModel.sibling``: the scene model's lattice and physics, nothing
rebuilt). Its state codes name states of that layout only; what an agent
observes is the feature vector, which carries the continuous positions. The
planning interface (``transition``, the solver, the greedy checks) stays on the
scene model's check sample, whose every layout has codes of its own.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.features import FeatureView
from uarm_tui.sim.interface import XY, LayoutInfo, StepInfo
from uarm_tui.sim.model import SceneModel
from uarm_tui.sim.state import ArmState
from uarm_tui.sim.uniform import clear_start, draw_layout, one_layout, valid_layout


@dataclasses.dataclass
class DrawnEpisode:
    model: SceneModel
    features: FeatureView
    state: ArmState
    info: StepInfo
    codes: dict[bytes, int] = dataclasses.field(default_factory=dict)  # feature bytes -> code (obs_index)
    seen: dict[int, np.ndarray] = dataclasses.field(default_factory=dict)

    @classmethod
    def start(cls, scene_model: SceneModel, rng: Any, options: dict[str, Any] | None,
              gripper_cell: Callable[[Any], int]) -> DrawnEpisode:
        """The episode in ``options``' layout or one drawn by ``rng``; ``gripper_cell``
        checks ``options["gripper"]`` (exploring starts) and gives its cell."""
        obj, bin_xy = _given_or_drawn(scene_model.scene, rng, options or {})
        model = scene_model.sibling(one_layout(obj, bin_xy))
        state = model.start_state_of(0)
        if options and "gripper" in options:
            cell = gripper_cell(options["gripper"])
            lat = model.lattice
            ix, iy, iz = lat.cell_indices(cell)
            if not clear_start(model.scene, lat.point(ix, iy, iz), bin_xy):  # beside the bin, below its rim
                cell = lat.cell(ix, iy, lat.index_of(model.scene.start[2], 2))
            state = state._replace(gripper=cell)
        seen = model.start_objects
        if options and "object_seen" in options:  # position noise: the policy is told another place
            if seen is None:
                raise ValueError("options['object_seen'] needs scene.layout.object = \"uniform\"")
            seen = {0: _point(options["object_seen"], "object_seen")}
        features = FeatureView(model.lattice, model.bins, seen)
        return cls(model, features, state, model.reset_info(state))

    @property
    def layout(self) -> LayoutInfo:
        return self.model.layouts[0].info()

    def observe(self, code: int) -> np.ndarray:
        """The feature vector of this episode's state ``code`` (remembered, read-only)."""
        obs = self.seen.get(code)
        if obs is None:
            obs = self.seen[code] = self.features.features(self.model.codec.decode(code))
            obs.flags.writeable = False
            self.codes[obs.tobytes()] = code
        return obs


def _point(value: Any, name: str) -> XY:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ValueError(f"options[{name!r}] must be an (x, y) pair in metres, got {value!r}")
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"options[{name!r}] must be an (x, y) pair in metres, got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"options[{name!r}] must be finite, got {value!r}")
    return (x, y)


def _given_or_drawn(scene: SceneConfig, rng: Any, options: dict[str, Any]) -> tuple[XY, XY]:
    """``options["object"]``/``options["bin"]`` where given (a fixed part is where
    the scene puts it), the rest drawn with ``rng`` to fit them."""
    if "object" not in options and "bin" not in options:
        return draw_layout(scene, rng)
    fixed = {"object": (scene.object.x, scene.object.y), "bin": (scene.bin.x, scene.bin.y)}
    parts: list[XY | None] = []
    for name in ("object", "bin"):
        mode = getattr(scene.layout, name)
        if name in options:
            if mode != "uniform":
                raise ValueError(f"options[{name!r}]: scene.layout.{name} is {mode!r}, not \"uniform\"")
            parts.append(_point(options[name], name))
        else:
            parts.append(None if mode == "uniform" else fixed[name])
    obj, bin_xy = parts
    if obj is None or bin_xy is None:  # one part given, the other uniform: drawn to fit it
        given = "object" if obj is not None else "bin"
        try:
            return draw_layout(scene, rng, obj, bin_xy)
        except ValueError as exc:
            raise ValueError(f"options[{given!r}]: {exc}") from None
    why = valid_layout(scene, obj, bin_xy)
    if why is not None:
        raise ValueError(f"options['object'], options['bin']: {why}")
    return obj, bin_xy
