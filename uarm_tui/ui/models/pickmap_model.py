"""The pick-from map's numbers: the greedy policy tried on every start layout of
the scene (``TrainingRun.test_layouts``), frozen for the screen.

Built on the training worker between episodes, like the heatmap's numbers, so
the screen never reads the live table. No textual import.
"""

from __future__ import annotations

import dataclasses
from typing import Any

XY = tuple[float, float]


@dataclasses.dataclass(frozen=True)
class LayoutMark:
    """The greedy policy from one layout: did it succeed, and in that layout's optimum?"""

    index: int
    object: XY
    bin: XY
    success: bool
    optimal: bool
    actions: int
    least_actions: int


@dataclasses.dataclass(frozen=True)
class PickMap:
    episode: int  # measured after this many episodes
    marks: tuple[LayoutMark, ...]
    held_out: tuple[int, ...] = ()  # layout indices never trained on (the scene's split)

    def held_out_marks(self) -> tuple[LayoutMark, ...]:
        chosen = set(self.held_out)
        return tuple(m for m in self.marks if m.index in chosen)

    @property
    def successes(self) -> int:
        return sum(m.success for m in self.marks)

    @property
    def optimal(self) -> int:
        return sum(m.optimal for m in self.marks)

    def by_object(self) -> dict[XY, tuple[LayoutMark, ...]]:
        """The layouts of each object position (one per bin position it is paired with)."""
        return _group(self.marks, lambda m: m.object)

    def by_bin(self) -> dict[XY, tuple[LayoutMark, ...]]:
        return _group(self.marks, lambda m: m.bin)


def _group(marks: tuple[LayoutMark, ...], key: Any) -> dict[XY, tuple[LayoutMark, ...]]:
    out: dict[XY, list[LayoutMark]] = {}
    for m in marks:
        out.setdefault(key(m), []).append(m)
    return {k: tuple(v) for k, v in out.items()}


def pick_map(run: Any) -> PickMap:
    """Every layout of ``run`` (a :class:`~uarm_tui.learn.run.TrainingRun`) tried
    greedily now, through its values' greedy action (no learning, no exploration)."""
    marks = []
    for lr in run.test_layouts():
        o, r = lr.optimum, lr.result
        marks.append(LayoutMark(o.index, tuple(o.object), tuple(o.bin), bool(r.success), lr.optimal, int(r.actions), o.least_actions))
    held = tuple(run.env.held_out_layouts)
    return PickMap(run.progress.episodes, tuple(marks), held)
