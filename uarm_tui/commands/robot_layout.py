"""``uarm-tui robot --object X,Y --bin X,Y``: a layout measured on the table, in the arm's base frame (mm).

The two points are turned into the scene's frame (the inverse of the program's
scene -> arm map) and placed in the table's scene: a uniform part anywhere
``sim.uniform.valid_layout`` accepts, a fixed or lattice part within
``MATCH_MM`` of where the scene has it (docs/robot.md, "A layout you measured").
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
from typing import Any

MATCH_MM = 2.0  # how far a measured point may be from a lattice layout's (or a fixed part's) position
MEASURE_MM = 10_000.0  # |X|, |Y| beyond any table the arm stands on


def mm_pair(text: str) -> tuple[float, float]:
    """``--object`` / ``--bin``: ``X,Y``, two finite numbers (mm), e.g. ``170,-10``."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be X,Y in mm in the arm's base frame (e.g. 170,-10), got {text!r}") from None
    if not all(math.isfinite(v) and abs(v) <= MEASURE_MM for v in (x, y)):
        raise argparse.ArgumentTypeError(f"X and Y must be numbers within ±{MEASURE_MM:g} mm, got {text!r}")
    return (x, y)


@dataclasses.dataclass(frozen=True)
class Measured:
    """The user's two points: as measured (arm frame, mm) and in the scene (m)."""

    object_mm: tuple[float, float]
    bin_mm: tuple[float, float]
    object: tuple[float, float]
    bin: tuple[float, float]

    def describe(self) -> str:
        return (
            f"object {_mm(self.object_mm)} mm = {_m(self.object)} m, bin {_mm(self.bin_mm)} mm = {_m(self.bin)} m "
            "in the scene"
        )


@dataclasses.dataclass(frozen=True)
class Placed:
    """How to start the episode in the measured layout: a lattice layout's index, or reset options."""

    layout: int | None
    options: dict[str, Any]
    note: str


def measured_of(args: argparse.Namespace, cfg: Any) -> Measured | None:
    """The measured layout of ``--object``/``--bin`` (None without them); one-line errors for a misuse."""
    from uarm_tui.errors import UarmError
    from uarm_tui.robot.transform import scene_xy
    from uarm_tui.sim.uniform import DIGITS

    obj, bin_mm = getattr(args, "object", None), getattr(args, "bin", None)
    if obj is None and bin_mm is None:
        return None
    if obj is None or bin_mm is None:
        raise UarmError("--object and --bin go together: measure both (mm in the arm's base frame)")
    if args.replay is not None:
        raise UarmError("--object and --bin run a table's greedy episode (--table): a replay brings its own layout", args.replay)

    def scene(p: tuple[float, float]) -> tuple[float, float]:  # to a micrometre, as drawn layouts are
        x, y = scene_xy(p[0], p[1], cfg)
        return (round(x, DIGITS) + 0.0, round(y, DIGITS) + 0.0)

    return Measured(obj, bin_mm, scene(obj), scene(bin_mm))


def place(scene: Any, layouts: Any, measured: Measured, where: Path) -> Placed:
    """Where the episode starts for ``measured`` in ``scene`` (``layouts``: the environment's ``env.layouts``);
    a one-line refusal naming the problem when the scene cannot hold it."""
    if scene.layout.uniform:
        return _uniform(scene, measured, where)
    return _lattice(layouts, measured, where)


def _uniform(scene: Any, measured: Measured, where: Path) -> Placed:
    from uarm_tui.errors import UarmError
    from uarm_tui.sim.uniform import valid_layout

    parts, options = {}, {}
    for name in ("object", "bin"):
        spec, seen = getattr(scene, name), getattr(measured, name)
        if getattr(scene.layout, name) == "uniform":
            parts[name] = options[name] = seen
            continue
        fixed = (spec.x, spec.y)
        off = math.dist(fixed, seen) * 1000.0
        if off > MATCH_MM:
            raise UarmError(
                f"refused, nothing sent: the scene's {name} is fixed at {_m(fixed)} m, and the measured {name} is "
                f"{off:.1f} mm from it (more than {MATCH_MM:g} mm; {measured.describe()})", where,
            )
        parts[name] = fixed
    why = valid_layout(scene, parts["object"], parts["bin"])
    if why is not None:
        raise UarmError(f"refused, nothing sent: the measured layout cannot be played: {why} ({measured.describe()})", where)
    return Placed(None, options, "")


def _lattice(layouts: Any, measured: Measured, where: Path) -> Placed:
    """The scene's one layout whose object and bin are both within ``MATCH_MM`` of the measured ones."""
    from uarm_tui.errors import UarmError

    def off(info: Any) -> float:
        return max(math.dist(info["object"], measured.object), math.dist(info["bin"], measured.bin)) * 1000.0

    nearest = min(layouts, key=off)
    if off(nearest) > MATCH_MM:
        raise UarmError(
            f"refused, nothing sent: this scene's layouts are on its lattice, and none of its {len(layouts):,} has the "
            f"object and the bin within {MATCH_MM:g} mm of the measured ones ({measured.describe()}; nearest: layout "
            f"{nearest['index']}, object {_m(nearest['object'])} m, bin {_m(nearest['bin'])} m, {off(nearest):.1f} mm "
            'off); a scene with [scene.layout] object = "uniform" takes any position', where,
        )
    return Placed(nearest["index"], {}, f"the scene's layout {nearest['index']}, {off(nearest):.1f} mm from the measured one")


def _mm(p: tuple[float, float]) -> str:
    return f"({p[0]:g}, {p[1]:g})"


def _m(p: Any) -> str:
    return f"({p[0]:.4f}, {p[1]:.4f})"
