"""The pick-from map of a uniform scene (``[scene.layout] object = "uniform"``):
its layouts are infinite, so instead of a mark per layout the map counts the
drawn training episodes by position, a density over the object's range.

Each lattice xy stands for the object positions nearest to it (within half a
step, 1 cm in ``scenes/anywhere.toml``: the point from which the gripper would
grasp such an object): the top grid gives the share of those episodes that
succeeded, coloured, the one under it how many there were. Above them, the
greedy policy on the scene's check sample (the layouts the greedy checks and the
stopping rule use). With a fixed object and a uniform bin, the bin's positions
are counted instead.
"""

from __future__ import annotations

from uarm_tui.numbers import count
from uarm_tui.ui.models.pickmap_model import Density, PickMap, percent
from uarm_tui.ui.widgets.lines import Canvas, Line, wrap

CELL = 4  # characters per lattice step across: a right-aligned 3-character number and a space
LABEL = 5  # "-.10 "
RATE_STYLES = (  # (least share, style, legend words): the first that the share reaches
    (0.95, "bold black on green3", "95%+"),
    (0.5, "bold black on yellow3", "50-94%"),
    (1e-9, "bold white on dark_orange3", "1-49%"),
    (0.0, "bold white on red3", "0%"),
)
EMPTY = "grey42"
COUNT = "grey62"


def check_summary(picks: PickMap) -> str:
    """``60 check layouts (drawn with split_seed 0: the greedy checks', the stopping rule's):
    greedy succeeds on 3 (5%), optimal on 1 (2%) · after episode 1,200``."""
    n, seed = picks.check_sample or (len(picks.marks), 0)
    return (
        f"{count(n)} check layout{'s' if n != 1 else ''} (drawn with split_seed {seed}: the greedy checks', "
        f"the stopping rule's): greedy succeeds on {count(picks.successes)} ({percent(picks.successes, n)}), "
        f"optimal on {count(picks.optimal)} ({percent(picks.optimal, n)}) · after episode {count(picks.episode)}"
    )


def density_summary(d: Density) -> str:
    cm = d.step * 100 / 2
    if not d.episodes:
        return f"drawn training episodes (since the dashboard opened): none yet; they are counted by the {d.what}'s nearest lattice point"
    return (
        f"drawn training episodes (since the dashboard opened): {count(d.episodes)}, {percent(d.successes, d.episodes)} "
        f"succeed; by the {d.what}'s nearest lattice point (within {cm:g} cm):"
    )


def rate_style(wins: int, n: int) -> str:
    share = wins / n
    return next(style for least, style, _ in RATE_STYLES if share >= least)


def short_count(n: int) -> str:
    """At most 3 characters: ``7``, ``999``, ``12k``, ``++`` past 99,999."""
    if n < 1000:
        return str(n)
    return f"{n // 1000}k" if n < 100_000 else "++"


def _axis(v: float) -> str:
    return f"{v:+.2f}".replace("0.", ".")


def density_grid(d: Density) -> list[Line]:
    """A top view of the lattice, highest y first, two lines per row of points: at
    each point the share of its episodes that succeeded (coloured), and under it,
    grey, how many there were; ``·`` where none was drawn."""
    ny, nx = len(d.counts), len(d.counts[0])
    title = "success % by position (grey: episodes)"
    canvas = Canvas(max(LABEL + nx * CELL, len(title)), 2 * ny + 2)
    canvas.text(0, 0, title, "bold")
    for row, iy in enumerate(reversed(range(ny))):
        top = 2 * row + 1
        canvas.text(0, top, _axis(d.y0 + iy * d.step), "grey62")
        for ix in range(nx):
            n, wins = d.counts[iy][ix], d.wins[iy][ix]
            left = LABEL + ix * CELL
            if n == 0:
                canvas.text(left, top, "  ·", EMPTY)
            else:
                canvas.text(left, top, f"{round(100 * wins / n):3d}", rate_style(wins, n))
                canvas.text(left, top + 1, f"{short_count(n):>3}", COUNT)
    canvas.text(LABEL, 2 * ny + 1, _axis(d.x0), "grey62")
    if nx > 1:
        canvas.text(LABEL + (nx - 1) * CELL - 1, 2 * ny + 1, _axis(d.x0 + (nx - 1) * d.step), "grey62")
    return canvas.lines()


def legend(width: int) -> list[Line]:
    items = [("share succeeding:", "grey62")] + [(words, style) for _, style, words in RATE_STYLES] + [("· none drawn", EMPTY)]
    return wrap(items, width)


def draw_uniform(picks: PickMap, width: int, height: int) -> list[Line]:
    """The check sample's line, then (as far as the height allows) the density's
    line, its grid and legend, and the check layouts that are not yet optimal."""
    lines: list[Line] = wrap([(check_summary(picks), "")], width)
    d = picks.density
    if d is None:
        return lines[:height]
    lines += wrap([(density_summary(d), "")], width) + density_grid(d) + legend(width)
    for m in [m for m in picks.marks if not m.optimal][:3]:
        how = f"{count(m.actions)} actions (optimum {count(m.least_actions)})" if m.success else "fails"
        where = f"object ({m.object[0]:+.3f}, {m.object[1]:+.3f}) bin ({m.bin[0]:+.3f}, {m.bin[1]:+.3f})"
        lines += wrap([(f"check layout {m.index}: {where}: {how}", "grey62")], width)
    return lines[:height]
