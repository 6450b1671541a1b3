"""The top of the simulator: what builds it from a scene, for everyone outside ``sim``.

``learn``, ``replay`` and ``ui`` import from the simulator only this module,
``sim.interface`` (the words and protocols) and ``sim.config`` (the settings).
Here are:

* the loaders of user files (:func:`load_scene`, :func:`scene_from_mapping`),
  which run the field checks (``SceneConfig`` itself) and then the derived ones
  (:func:`check_scene`), so every error names the file and the key;
* the derived checks: what the settings make together once the geometry is
  built (how many start layouts, how many observations), against the bounds;
* the builders: :func:`make_env`, :func:`scene_model` (the model with the
  layouts that can succeed), :func:`start_layouts` (those layouts' positions), :func:`space_sizes` and :func:`state_codec`
  (sizes and codes from pure geometry, no physics);
* the simulator's types that outside code holds (:class:`Lattice`,
  :class:`StateCodec`, :class:`ArmState`, :class:`SceneSnapshot`, ``draw``, the
  dashboard's painter (``paint_top``, ``paint_side``, :class:`ViewGrid`) and its
  vocabulary (``glyphs``);
  and, loaded on first use since they load Pymunk, ``PickPlaceEnv`` and
  ``SceneModel``).

Importing this module loads no Pymunk, gymnasium or numpy.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

from uarm_tui.errors import UarmError
from uarm_tui.settings import build, config_table, one_line
from uarm_tui.sim.config import MAX_LAYOUTS, MAX_OBSERVATIONS, SceneConfig
from uarm_tui.sim.egocentric import EgocentricView
from uarm_tui.sim.interface import LayoutInfo, PlanningEnv
from uarm_tui.sim.lattice import Lattice
from uarm_tui.sim.layouts import LayoutSet, observation_count
from uarm_tui.sim.uniform import candidate_count, candidate_layouts, valid_layout
from uarm_tui.sim import glyphs
from uarm_tui.sim.render import SceneSnapshot, ViewGrid, draw, gripper_char, paint_side, paint_top, span
from uarm_tui.sim.state import ArmState, StateCodec

if TYPE_CHECKING:
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.sim.model import SceneModel

__all__ = [
    "ArmState", "Lattice", "PickPlaceEnv", "SceneModel", "SceneSnapshot", "StateCodec", "ViewGrid", "check_scene", "draw",
    "glyphs", "gripper_char", "load_scene", "make_env", "paint_side", "paint_top", "scene_from_mapping", "scene_model",
    "sampled_env", "space_sizes", "span", "start_layouts", "state_codec", "layout_env", "valid_layout",
]  # fmt: skip


# --- the derived checks and the loaders ------------------------------------------------
def check_scene(scene: SceneConfig) -> LayoutSet:
    """Refuse a scene whose settings are each valid but make too much together:
    no valid start layout, more layouts than can be solved, or more observations
    than a table can index. The layouts are counted before any is built (a scene
    can make millions). Returns the candidate layouts."""
    count = candidate_count(scene)
    if not count:
        raise ValueError(
            f"scene.layout (object = {scene.layout.object}, bin = {scene.layout.bin}) has no valid layout: no object "
            "position reachable straight down has a bin position inside the space, clear of it, with a drop point"
        )
    if count > MAX_LAYOUTS:
        raise ValueError(
            f"scene.layout makes {count:,} layouts; at most {MAX_LAYOUTS:,} are supported "
            "(each is solved exactly: a larger step or a smaller space)"
        )
    layouts = candidate_layouts(scene)
    n = observation_count(scene, len(layouts.bins))
    if scene.egocentric:
        n = max(n, EgocentricView(Lattice(scene), layouts.bins).n)
    if n > MAX_OBSERVATIONS:
        raise ValueError(f"the scene makes {n:,} observations; at most {MAX_OBSERVATIONS:,} are supported")
    return layouts


def scene_from_mapping(data: Mapping[str, Any], where: str | None = None) -> SceneConfig:
    """A scene from a ``[scene]`` table (``where`` names its file in errors), checked whole."""
    scene = build(SceneConfig, data, where, prefix="scene.")
    try:
        check_scene(scene)
    except ValueError as exc:
        raise UarmError(one_line(exc), where) from None
    return scene


def load_scene(path: str | Path | None) -> SceneConfig:
    """The ``[scene]`` table of a TOML config file, or the default scene."""
    if path is None:
        return SceneConfig()
    return scene_from_mapping(config_table(path, "scene"), str(path))


# --- the builders ----------------------------------------------------------------------
def make_env(scene: SceneConfig | None = None) -> PlanningEnv:
    """A fresh environment for ``scene`` (its own model). Loads Pymunk."""
    from uarm_tui.sim.env import PickPlaceEnv

    scene = scene or SceneConfig()
    check_scene(scene)
    return PickPlaceEnv(scene)


def scene_model(scene: SceneConfig | None = None, cache: bool = True) -> "SceneModel":
    """The model of ``scene`` with its start layouts (those that can succeed),
    to share between environments (``PickPlaceEnv(model=...)``). Loads Pymunk."""
    from uarm_tui.sim.model import SceneModel
    from uarm_tui.sim.witness import start_layouts

    scene = scene or SceneConfig()
    check_scene(scene)
    return SceneModel(scene, cache=cache, layouts=start_layouts(scene))


def layout_env(base: "SceneModel", obj: tuple[float, float], bin_xy: tuple[float, float]) -> "PickPlaceEnv":
    """An environment whose one layout (index 0) is ``obj``, ``bin_xy`` (a uniform
    scene's drawn one, say), sharing ``base``'s lattice and physics: nothing rebuilt.
    Its model, ``observe`` and ``transition`` speak of that layout (its ``reset()``
    still draws anew in a uniform scene). The dashboard's drawings and play mode use it."""
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.sim.uniform import one_layout

    return PickPlaceEnv(model=base.sibling(one_layout(tuple(obj), tuple(bin_xy), 0)))  # type: ignore[arg-type]


MAX_SAMPLED_LAYOUTS = 10_000  # test --layouts N on a uniform scene: each is solved exactly


def sampled_env(scene: SceneConfig, n: int, seed: int) -> PlanningEnv:
    """An environment of the uniform ``scene`` whose layouts are ``n`` others drawn
    with ``seed`` (each with its own state codes): the scene, and so the digest a
    table was trained for, is unchanged. Loads Pymunk."""
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.sim.model import SceneModel
    from uarm_tui.sim.uniform import sample_layouts

    check_scene(scene)
    if not scene.layout.uniform:
        raise ValueError("sampled layouts need a uniform scene ([scene.layout] object or bin = \"uniform\")")
    if not 1 <= n <= MAX_SAMPLED_LAYOUTS:
        raise ValueError(f"the number of sampled layouts must be in [1, {MAX_SAMPLED_LAYOUTS:,}], got {n:,}")
    return PickPlaceEnv(model=SceneModel(scene, layouts=sample_layouts(scene, n, seed)))


def start_layouts(scene: SceneConfig) -> tuple[LayoutInfo, ...]:
    """The scene's start layouts as ``env.layouts`` has them (random layouts:
    those that can succeed, which takes the simulator to find). Loads Pymunk."""
    from uarm_tui.sim.witness import start_layouts as layout_set

    check_scene(scene)
    return tuple(lay.info() for lay in layout_set(scene).layouts)


def space_sizes(scene: SceneConfig) -> tuple[int, int]:
    """``(observations, actions)`` of ``scene``, from its lattice and state codec
    alone: no physics is built (table files are checked against these)."""
    codec = state_codec(scene)
    if scene.egocentric:
        return EgocentricView(codec.lattice, candidate_layouts(scene).bins).n, codec.lattice.n_actions
    return codec.n, codec.lattice.n_actions


def state_codec(scene: SceneConfig) -> StateCodec:
    """The scene's ``StateCodec`` (as the model builds it: one bin slot per bin
    position its layouts use), from pure geometry."""
    return StateCodec(Lattice(scene), len(candidate_layouts(scene).bins))


def __getattr__(name: str) -> Any:
    """``PickPlaceEnv`` and ``SceneModel`` on first use (PEP 562): they load Pymunk."""
    if name == "PickPlaceEnv":
        from uarm_tui.sim.env import PickPlaceEnv

        return PickPlaceEnv
    if name == "SceneModel":
        from uarm_tui.sim.model import SceneModel

        return SceneModel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
