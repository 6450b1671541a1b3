"""The scene's drawing vocabulary: one glyph per thing, for every drawing.

The dashboard's scene panel, the environment's ``ansi`` mode and ``replay
--print`` all draw with these glyphs (through :mod:`uarm_tui.sim.render`) and
print the same legend, so a mark means the same thing everywhere.
"""

from __future__ import annotations

GRIPPER_OPEN, GRIPPER_ENGAGED, GRIPPER_HOLDING = "G", "E", "H"
FINGER = "┃"  # the gripper's body above its tip (side view)
OBJECT = "█"  # standing, held or in the bin: a column its height tall in the side view
TOPPLED = "▬"  # lying on its side: its length across in the side view
START = "○"  # where this episode's object started (random layouts)
WALL = "▒"  # the bin's walls, their height tall in the side view
POINT = "·"  # a lattice point the gripper can reach
PATH = "•"  # the gripper's path during the current move
TARGET = "+"  # where the next move goes (play mode)
OFF_VIEW = {"left": "◂", "right": "▸", "up": "▴", "down": "▾"}  # an object pushed out of the drawn space

# (glyphs, meaning), in the legend's order; ``optional`` ones are listed only where they can appear
LEGEND_ITEMS = (
    (GRIPPER_OPEN, "open"),
    (GRIPPER_ENGAGED, "engaged"),
    (GRIPPER_HOLDING, "holding"),
    (FINGER, "arm"),
    (OBJECT, "object"),
    (TOPPLED, "toppled"),
    (START, "start"),
    (WALL, "bin wall"),
    (POINT, "point"),
    (PATH, "path"),
    (TARGET, "target"),
    ("".join(OFF_VIEW.values()), "off view"),
)
OPTIONAL = {START, TARGET}


def legend_items(start: bool = False, target: bool = False) -> list[str]:
    """``["G open", "E engaged", ...]``: the start mark only for random layouts, the
    target only in play mode."""
    shown = {START: start, TARGET: target}
    return [f"{g} {meaning}" for g, meaning in LEGEND_ITEMS if shown.get(g, True)]


def legend(start: bool = False, target: bool = False) -> str:
    return "  ".join(legend_items(start, target))
