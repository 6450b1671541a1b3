"""The pick-from map's numbers: the greedy policy tried on every start layout of
the scene (``TrainingRun.test_layouts``), frozen for the screen. A uniform
scene's layouts are infinite: its map counts the drawn training episodes by
position instead (:class:`Density`), beside the greedy policy on its check sample.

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
    check_sample: tuple[int, int] | None = None  # a uniform scene: its layouts are a check sample (size, split_seed)
    density: "Density | None" = None  # a uniform scene: the drawn training episodes by position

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


def percent(part: int, whole: int) -> str:
    return f"{100 * part / whole:.0f}%" if whole else "-"


def _group(marks: tuple[LayoutMark, ...], key: Any) -> dict[XY, tuple[LayoutMark, ...]]:
    out: dict[XY, list[LayoutMark]] = {}
    for m in marks:
        out.setdefault(key(m), []).append(m)
    return {k: tuple(v) for k, v in out.items()}


def pick_map(run: Any, density: "Density | None" = None) -> PickMap:
    """Every layout of ``run`` (a :class:`~uarm_tui.learn.run.TrainingRun`) tried
    greedily now, through its values' greedy action (no learning, no exploration);
    in a uniform scene those are its check sample, and ``density`` the drawn
    training episodes so far."""
    marks = []
    for lr in run.test_layouts():
        o, r = lr.optimum, lr.result
        marks.append(LayoutMark(o.index, tuple(o.object), tuple(o.bin), bool(r.success), lr.optimal, int(r.actions), o.least_actions))
    held = tuple(run.env.held_out_layouts)
    spec = run.env.scene.layout
    sample = (len(marks), spec.split_seed) if spec.uniform else None
    return PickMap(run.progress.episodes, tuple(marks), held, sample, density)


# --- a uniform scene: drawn training episodes counted by where the layout put the object
@dataclasses.dataclass(frozen=True)
class Density:
    """Drawn training episodes counted by their object's (or, with a fixed object,
    their bin's) nearest lattice xy: each point stands for the positions within half
    a step of it. ``counts[iy][ix]`` and ``wins[iy][ix]``, ``iy`` 0 at the lowest y."""

    what: str  # "object" or "bin": which part's position is counted
    x0: float
    y0: float
    step: float
    counts: tuple[tuple[int, ...], ...]
    wins: tuple[tuple[int, ...], ...]

    @property
    def episodes(self) -> int:
        return sum(map(sum, self.counts))

    @property
    def successes(self) -> int:
        return sum(map(sum, self.wins))


class DensityCounter:
    """The counts behind :class:`Density`, kept on the training worker: one integer
    pair per lattice xy, so its size is the lattice's however long training runs."""

    def __init__(self, scene: Any) -> None:
        nx, ny, _ = scene.counts()
        (self.x0, _), (self.y0, _), _ = scene.ranges()
        self.step = scene.step
        self.what = "object" if scene.layout.object == "uniform" else "bin"
        self.nx, self.ny = nx, ny
        self.counts = [[0] * nx for _ in range(ny)]
        self.wins = [[0] * nx for _ in range(ny)]

    def cell(self, xy: XY) -> tuple[int, int]:
        """The nearest lattice xy's indices (clamped into the lattice)."""
        ix = min(max(round((xy[0] - self.x0) / self.step), 0), self.nx - 1)
        iy = min(max(round((xy[1] - self.y0) / self.step), 0), self.ny - 1)
        return ix, iy

    def add(self, result: Any) -> None:
        """Count ``result`` (an ``EpisodeResult``) if it played a drawn layout (index -1)
        whose positions it carries; any other episode is not counted."""
        info = result.layout_info
        if info is None or info["index"] != -1:
            return
        ix, iy = self.cell(info[self.what])
        self.counts[iy][ix] += 1
        self.wins[iy][ix] += bool(result.success)

    def frozen(self) -> Density:
        return Density(self.what, self.x0, self.y0, self.step, tuple(map(tuple, self.counts)), tuple(map(tuple, self.wins)))
