"""``test --layouts N --noise MM,...``: the greedy policy told the object a little off.

For each level r (mm) every sampled layout is played once more, the physics with
the object where it is and the policy told it is r mm away, in a direction drawn
per layout from the layout seed (the same direction at every level, so the curve
compares like with like). A told position outside the object's range is clipped
to it (the episode still counts; how many were clipped is reported).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import random
from typing import Any

from uarm_tui.settings import Range, show_value

NOISE_RANGE = Range(0.0, 50.0)  # mm: beyond the capture radius (14.5 mm in scenes/anywhere.toml) nothing is left to learn
MAX_NOISE_LEVELS = 20
_MAX_TEXT = 400  # characters of --noise read at all


def noise_levels(text: str) -> tuple[float, ...]:
    """An argparse ``type``: ``0,1,2.5`` -> ``(0.0, 1.0, 2.5)`` (mm), bounded before it is split."""
    if len(text) > _MAX_TEXT or text.count(",") >= MAX_NOISE_LEVELS:
        raise argparse.ArgumentTypeError(f"at most {MAX_NOISE_LEVELS} levels, comma-separated (e.g. 0,1,2,3,4,5)")
    levels = []
    for part in text.split(","):
        try:
            mm = float(part)
        except ValueError:
            mm = math.nan
        if not (math.isfinite(mm) and NOISE_RANGE.contains(mm)):
            raise argparse.ArgumentTypeError(
                f"each level must be a number of millimetres in {NOISE_RANGE}, got {show_value(part)}"
            )
        if mm in levels:
            raise argparse.ArgumentTypeError(f"level {mm:g} mm is given twice")
        levels.append(mm)
    return tuple(levels)


def noise_angle(seed: int, layout: int) -> float:
    """The direction (radians) layout ``layout``'s told position is off in, from the layout seed alone."""
    return random.Random(f"uarm-tui-noise:{seed}:{layout}").uniform(0.0, 2.0 * math.pi)


Box = tuple[tuple[float, float], tuple[float, float]]


def told_position(true_xy: tuple[float, float], mm: float, angle: float, box: Box) -> tuple[tuple[float, float], bool]:
    """Where the policy is told the object is: ``mm`` off ``true_xy`` along ``angle``,
    clipped to ``box`` (the object's range); and whether it was clipped. At 0 mm it is
    the true position, whatever the range's last micrometre."""
    if mm == 0.0:
        return (true_xy[0], true_xy[1]), False
    r = mm / 1000.0
    x, y = true_xy[0] + r * math.cos(angle), true_xy[1] + r * math.sin(angle)
    (x0, x1), (y0, y1) = box
    cx, cy = min(max(x, x0), x1), min(max(y, y0), y1)
    return (cx, cy), (cx, cy) != (x, y)


@dataclasses.dataclass(frozen=True)
class NoiseLevel:
    mm: float
    results: list  # one LayoutResult per layout, in layout order
    clipped: int  # told positions clipped to the object's range


def noise_curve(run: Any, levels: tuple[float, ...], seed: int) -> list[NoiseLevel]:
    """Each level's greedy episodes on ``run``'s (sampled) layouts, against their optima."""
    from uarm_tui.learn.episode import episode_seed, run_episode
    from uarm_tui.learn.stopping import LayoutResult
    from uarm_tui.sim.uniform import uniform_ranges

    box = uniform_ranges(run.scene)[0]
    optima = run.optima
    angles = [noise_angle(seed, o.index) for o in optima]
    out = []
    for mm in levels:
        results, clipped = [], 0
        for o, angle in zip(optima, angles):
            seen, off = told_position(o.object, mm, angle, box)
            clipped += off
            options = {"object": o.object, "bin": o.bin, "object_seen": seen}
            rng = random.Random(episode_seed(seed, 0))  # a greedy episode draws nothing
            r = run_episode(run.env, run.learner, 0, 0.0, rng, learn=False, greedy=True, reset_options=options)
            results.append(LayoutResult(o, r))
        out.append(NoiseLevel(mm, results, clipped))
    return out
