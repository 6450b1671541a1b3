"""Continuous layouts (``[scene.layout] object = "uniform"``, ``bin = "uniform"``):
the object and the bin anywhere in a range, a new draw every training episode.

A drawn pair is kept when it can succeed, decided without enumerating
(``valid_layout``): the bin has a drop point, and every lattice xy that can grasp
the object (within ``scene.gripper.capture``) is clear of the bin. Pairs are
drawn by rejection, positions rounded to a micrometre. The ranges and why these
checks suffice: docs/simulator.md, "Continuous layouts"."""

from __future__ import annotations

import functools
import math
from typing import Any

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.interface import XY
from uarm_tui.sim.layouts import H_EPS, Layout, LayoutSet, count_layouts, drop_points, enumerate_layouts, outline_distance

DIGITS = 6  # a micrometre
MAX_DRAWS = 10_000  # tries for one valid pair before the scene is refused

Box = tuple[tuple[float, float], tuple[float, float]]  # (x min, x max), (y min, y max)


def lattice_box(scene: SceneConfig) -> Box:
    """The lattice xy the gripper can stand over: every one with relative moves,
    the interior ones with lattice moves."""
    (x0, x1), (y0, y1), _ = scene.ranges()
    edge = 0.0 if scene.relative else scene.step
    return (x0 + edge, x1 - edge), (y0 + edge, y1 - edge)


def uniform_ranges(scene: SceneConfig) -> tuple[Box, Box]:
    """Where a uniform object's and a uniform bin's centres are drawn from (a
    fixed part's range is its configured centre)."""
    (x0, x1), (y0, y1), _ = scene.ranges()
    o, b = scene.object, scene.bin
    if scene.layout.object == "uniform":
        (lx0, lx1), (ly0, ly1) = lattice_box(scene)
        obj: Box = ((max(lx0, x0 + o.radius), min(lx1, x1 - o.radius)), (max(ly0, y0 + o.radius), min(ly1, y1 - o.radius)))
    else:
        obj = ((o.x, o.x), (o.y, o.y))
    if scene.layout.bin == "uniform":
        bins: Box = ((x0 + b.half_width, x1 - b.half_width), (y0 + b.half_depth, y1 - b.half_depth))
    else:
        bins = ((b.x, b.x), (b.y, b.y))
    return obj, bins


def uniform_bin_box(scene: SceneConfig) -> Box | None:
    """A uniform scene's range of bin centres (the egocentric digits' shared
    ranges, ``sim/egocentric.py``); ``None`` unless the layouts are uniform."""
    return uniform_ranges(scene)[1] if scene.layout.uniform else None


def grasp_points(scene: SceneConfig, obj: XY) -> list[XY]:
    """The lattice xy (in the gripper's reach) over which the open fingers, coming
    straight down, close around an object standing at ``obj``."""
    step, reach = scene.step, scene.gripper.capture
    (x0, _), (y0, _), _ = scene.ranges()
    (bx0, bx1), (by0, by1) = lattice_box(scene)
    out = []
    for ix in range(math.floor((obj[0] - reach - x0) / step), math.ceil((obj[0] + reach - x0) / step) + 1):
        for iy in range(math.floor((obj[1] - reach - y0) / step), math.ceil((obj[1] + reach - y0) / step) + 1):
            x, y = round(x0 + ix * step, 10), round(y0 + iy * step, 10)
            inside = bx0 - H_EPS <= x <= bx1 + H_EPS and by0 - H_EPS <= y <= by1 + H_EPS
            if inside and math.hypot(x - obj[0], y - obj[1]) <= reach + H_EPS:
                out.append((x, y))
    return out


def start_heights(scene: SceneConfig) -> range:
    """A continuous scene's exploring-start levels: every lattice height above the
    object's top (so an open gripper starting there touches no object, wherever it
    stands; the bin is checked per layout by ``clear_start``)."""
    nz = scene.counts()[2]
    lowest = int(math.floor(scene.object.height / scene.step + 1e-9)) + 1
    return range(min(lowest, nz - 1), nz)


def clear_start(scene: SceneConfig, gripper: tuple[float, float, float], bin_xy: XY) -> bool:
    """Does an open gripper at ``gripper`` touch nothing of a layout whose bin is at
    ``bin_xy``? Above the bin's rim, or below it with the fingers clear of its outline
    (the object is below every ``start_heights`` level; at the rim, as at the start, nothing touches)."""
    x, y, z = gripper
    return z >= scene.bin.height - H_EPS or outline_distance(scene, (x, y), bin_xy) > scene.gripper.radius + H_EPS


def valid_layout(scene: SceneConfig, obj: XY, bin_xy: XY) -> str | None:
    """Why the pair cannot be a start layout (``None``: it can succeed)."""
    ((ox0, ox1), (oy0, oy1)), ((bx0, bx1), (by0, by1)) = uniform_ranges(scene)
    if not (ox0 - H_EPS <= obj[0] <= ox1 + H_EPS and oy0 - H_EPS <= obj[1] <= oy1 + H_EPS):
        return f"the object at ({obj[0]:g}, {obj[1]:g}) is outside its range x {ox0:g}..{ox1:g}, y {oy0:g}..{oy1:g}"
    if not (bx0 - H_EPS <= bin_xy[0] <= bx1 + H_EPS and by0 - H_EPS <= bin_xy[1] <= by1 + H_EPS):
        return f"the bin at ({bin_xy[0]:g}, {bin_xy[1]:g}) is outside its range x {bx0:g}..{bx1:g}, y {by0:g}..{by1:g}"
    grasps = grasp_points(scene, obj) if scene.layout.object == "uniform" else [obj]
    if not grasps:
        return f"no lattice xy can grasp the object at ({obj[0]:g}, {obj[1]:g})"
    g, o = scene.gripper, scene.object
    # every grasping xy is within capture of the object: clear of the bin by the fingers' and the held
    # object's radius when the object is; a fixed object stands on its grasping xy (check_geometry's rule)
    clearance = max(g.radius, o.radius) + g.capture if scene.layout.object == "uniform" else g.radius + o.radius
    if outline_distance(scene, obj, bin_xy) <= clearance:
        return "the bin is too close to the object (no room for the fingers between them)"
    if not drop_points(scene, bin_xy):
        return f"the bin at ({bin_xy[0]:g}, {bin_xy[1]:g}) has no drop point (no lattice xy over its opening)"
    return None


def draw_layout(scene: SceneConfig, rng: Any, obj: XY | None = None, bin_xy: XY | None = None) -> tuple[XY, XY]:
    """A valid ``(object, bin)`` pair drawn uniformly from the ranges by ``rng`` (a
    numpy ``Generator``), by rejection; a part given (``obj``, ``bin_xy``) is held
    and only the other drawn, to fit it."""
    (ox, oy), (bx, by) = uniform_ranges(scene)
    why = None
    for _ in range(MAX_DRAWS):
        u = rng.random(4)
        o = obj or (round(ox[0] + (ox[1] - ox[0]) * float(u[0]), DIGITS), round(oy[0] + (oy[1] - oy[0]) * float(u[1]), DIGITS))
        b = bin_xy or (round(bx[0] + (bx[1] - bx[0]) * float(u[2]), DIGITS), round(by[0] + (by[1] - by[0]) * float(u[3]), DIGITS))
        why = valid_layout(scene, o, b)
        if why is None:
            return o, b
    if obj is not None or bin_xy is not None:
        raise ValueError(f"no {'bin' if obj is not None else 'object'} position fits it in {MAX_DRAWS:,} draws: {why}")
    raise ValueError(
        f"scene.layout: no valid uniform layout in {MAX_DRAWS:,} draws (the bin leaves no room for the object: "
        "a larger active space or a smaller bin)"
    )


def one_layout(obj: XY, bin_xy: XY, index: int = -1) -> LayoutSet:
    """A layout set of one continuous layout (a training episode's draw: index -1)."""
    return LayoutSet((bin_xy,), (Layout(index, obj, bin_xy, 0),))


@functools.lru_cache(maxsize=16)
def sample_layouts(scene: SceneConfig, n: int, seed: int) -> LayoutSet:
    """``n`` layouts drawn with ``seed``, each with its own bin slot (so every
    state of every one has its own code)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    pairs = [draw_layout(scene, rng) for _ in range(n)]
    return LayoutSet(tuple(b for _, b in pairs), tuple(Layout(i, o, b, i) for i, (o, b) in enumerate(pairs)))


def candidate_layouts(scene: SceneConfig) -> LayoutSet:
    """A scene's candidate start layouts: the lattice ones (``enumerate_layouts``),
    or a uniform scene's check sample (``checks`` layouts drawn with ``split_seed``)."""
    if scene.layout.uniform:
        return sample_layouts(scene, scene.layout.checks, scene.layout.split_seed)
    return enumerate_layouts(scene)


def candidate_count(scene: SceneConfig) -> int:
    """``len(candidate_layouts(scene).layouts)`` without building a lattice scene's."""
    return scene.layout.checks if scene.layout.uniform else count_layouts(scene)
