"""The discrete geometry: lattice points, gripper cells, move targets and the action list.

Cells index every lattice point (``cell = (ix * ny + iy) * nz + iz``). Move targets
are the interior points; action ``a < n_moves`` moves to target ``a`` (ordered by
height level, then y, then x, so each height is one contiguous block for the
heatmap), then come "engage" and "disengage".
"""

from __future__ import annotations

import dataclasses
from functools import cached_property

from uarm_tui.sim.config import SceneConfig

Point = tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class Lattice:
    scene: SceneConfig

    @cached_property
    def shape(self) -> tuple[int, int, int]:
        return self.scene.counts()

    @property
    def n_cells(self) -> int:
        nx, ny, nz = self.shape
        return nx * ny * nz

    @property
    def n_xy(self) -> int:
        nx, ny, _ = self.shape
        return nx * ny

    @cached_property
    def target_shape(self) -> tuple[int, int, int]:
        """Interior points along x, y and z."""
        nx, ny, nz = self.shape
        return nx - 2, ny - 2, nz - 2

    @property
    def n_moves(self) -> int:
        tx, ty, tz = self.target_shape
        return tx * ty * tz

    @property
    def n_actions(self) -> int:
        return self.n_moves + 2

    @property
    def engage(self) -> int:
        return self.n_moves

    @property
    def disengage(self) -> int:
        return self.n_moves + 1

    # --- indices and coordinates -------------------------------------------------
    def coord(self, index: int, axis: int) -> float:
        lo = self.scene.ranges()[axis][0]
        return round(lo + index * self.scene.step, 10)

    def point(self, ix: int, iy: int, iz: int) -> Point:
        return (self.coord(ix, 0), self.coord(iy, 1), self.coord(iz, 2))

    def index_of(self, value: float, axis: int) -> int:
        lo = self.scene.ranges()[axis][0]
        return int(round((value - lo) / self.scene.step))

    def cell(self, ix: int, iy: int, iz: int) -> int:
        _, ny, nz = self.shape
        return (ix * ny + iy) * nz + iz

    def cell_indices(self, cell: int) -> tuple[int, int, int]:
        _, ny, nz = self.shape
        ixy, iz = divmod(cell, nz)
        ix, iy = divmod(ixy, ny)
        return ix, iy, iz

    @cached_property
    def _cell_points(self) -> tuple[Point, ...]:
        return tuple(self.point(*self.cell_indices(c)) for c in range(self.n_cells))

    def cell_point(self, cell: int) -> Point:
        """The lattice point of ``cell`` (from a table: this runs on every step)."""
        return self._cell_points[cell]

    def cell_of_point(self, p: Point) -> int:
        return self.cell(*(self.index_of(v, a) for a, v in enumerate(p)))

    def xy_cell(self, ix: int, iy: int) -> int:
        return ix * self.shape[1] + iy

    def xy_indices(self, xy: int) -> tuple[int, int]:
        return divmod(xy, self.shape[1])

    @cached_property
    def _xy_points(self) -> tuple[tuple[float, float], ...]:
        return tuple((self.coord(ix, 0), self.coord(iy, 1)) for ix, iy in map(self.xy_indices, range(self.n_xy)))

    def xy_point(self, xy: int) -> tuple[float, float]:
        return self._xy_points[xy]

    def xy_of_point(self, x: float, y: float) -> int:
        return self.xy_cell(self.index_of(x, 0), self.index_of(y, 1))

    # --- actions -----------------------------------------------------------------
    def target_indices(self, action: int) -> tuple[int, int, int]:
        """Lattice indices (ix, iy, iz) of a move action's target."""
        tx, ty, _ = self.target_shape
        izy, jx = divmod(action, tx)
        jz, jy = divmod(izy, ty)
        return jx + 1, jy + 1, jz + 1

    def move_action(self, ix: int, iy: int, iz: int) -> int:
        """The move action whose target is the interior point (ix, iy, iz)."""
        tx, ty, _ = self.target_shape
        return ((iz - 1) * ty + (iy - 1)) * tx + (ix - 1)

    @cached_property
    def _targets(self) -> tuple[Point, ...]:
        return tuple(self.point(*self.target_indices(a)) for a in range(self.n_moves))

    @cached_property
    def target_cells(self) -> tuple[int, ...]:
        """The gripper cell after each move action."""
        return tuple(self.cell(*self.target_indices(a)) for a in range(self.n_moves))

    def target(self, action: int) -> Point:
        return self._targets[action]

    def is_move(self, action: int) -> bool:
        return 0 <= action < self.n_moves

    def label(self, action: int) -> str:
        """A readable name, e.g. ``move (-0.24, -0.08, 0.06)`` or ``engage``."""
        if action == self.engage:
            return "engage"
        if action == self.disengage:
            return "disengage"
        x, y, z = self.target(action)
        return f"move ({x:.2f}, {y:.2f}, {z:.2f})"

    @cached_property
    def labels(self) -> tuple[str, ...]:
        return tuple(self.label(a) for a in range(self.n_actions))
