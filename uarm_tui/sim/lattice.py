"""The discrete geometry: lattice points, gripper cells, move targets and the action list.

Cells index every lattice point (``cell = (ix * ny + iy) * nz + iz``). Move targets
are the interior points. With ``scene.actions = "lattice"`` (the report's set)
action ``a < n_moves`` moves to target ``a`` (ordered by height level, then y,
then x, so each height is one contiguous block for the heatmap). With
``"relative"`` the six moves are one lattice step along +x, -x, +y, -y, +z, -z
from wherever the gripper is, to any lattice point above the floor level (the
faces of the active space included: the start is on its top face). A step that
would leave the lattice, or put the tip on the floor, is *blocked*: the gripper
stays where it is and the action costs what any move costs. Then come "engage"
and "disengage".
"""

from __future__ import annotations

import dataclasses
from functools import cached_property

import numpy as np

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.interface import RELATIVE_MOVES, Point

__all__ = ["Lattice", "Point", "RELATIVE_MOVES"]


@dataclasses.dataclass(frozen=True)
class Lattice:
    scene: SceneConfig

    @cached_property
    def shape(self) -> tuple[int, int, int]:
        return self.scene.counts()

    @cached_property
    def grasp_levels(self) -> int:
        """The levels a held object can hang at (1: the fingers one step above its base)."""
        return self.scene.levels(self.scene.object.height, "object.height") - 1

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
    def relative(self) -> bool:
        return self.scene.relative

    @property
    def n_moves(self) -> int:
        if self.relative:
            return len(RELATIVE_MOVES)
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
    def is_target(self, ix: int, iy: int, iz: int) -> bool:
        """Is (ix, iy, iz) an interior point (where a move may end)?"""
        nx, ny, nz = self.shape
        return 0 < ix < nx - 1 and 0 < iy < ny - 1 and 0 < iz < nz - 1

    def is_relative_target(self, ix: int, iy: int, iz: int) -> bool:
        """Can a relative move end at (ix, iy, iz)? Any lattice point above the floor."""
        nx, ny, nz = self.shape
        return 0 <= ix < nx and 0 <= iy < ny and 0 < iz < nz

    def relative_target(self, cell: int, action: int) -> int:
        """The cell a relative move from ``cell`` ends in: ``cell`` itself when blocked."""
        axis, sign, _ = RELATIVE_MOVES[action]
        idx = list(self.cell_indices(cell))
        idx[axis] += sign
        return self.cell(*idx) if self.is_relative_target(*idx) else cell

    @cached_property
    def _relative_targets(self) -> tuple[tuple[int, ...], ...]:
        return tuple(tuple(self.relative_target(c, a) for a in range(len(RELATIVE_MOVES))) for c in range(self.n_cells))

    def move_targets(self, cell: int) -> tuple[int, ...]:
        """The gripper cell after each move action from ``cell`` (a blocked relative
        move leaves it in ``cell``). From a table: this runs on every planning step."""
        return self._relative_targets[cell] if self.relative else self.target_cells

    def move_target(self, cell: int, action: int) -> int:
        return self.move_targets(cell)[action]

    def blocked(self, cell: int, action: int) -> bool:
        """A relative move that cannot leave ``cell`` (never for lattice moves)."""
        return self.relative and self.move_target(cell, action) == cell

    def blocked_moves(self, cell: int) -> tuple[int, ...]:
        """Every move action that cannot leave ``cell`` (none for lattice moves)."""
        if not self.relative:
            return ()
        return tuple(a for a in range(self.n_moves) if self.blocked(cell, a))

    @cached_property
    def blocked_table(self) -> np.ndarray:
        """``(n_cells, n_actions)`` booleans: ``blocked`` of every cell and action, for
        masks over many states at once (``PickPlaceEnv.blocked_actions``)."""
        table = np.zeros((self.n_cells, self.n_actions), dtype=bool)
        for cell in range(self.n_cells):
            table[cell, list(self.blocked_moves(cell))] = True
        return table

    def target_indices(self, action: int) -> tuple[int, int, int]:
        """Lattice indices (ix, iy, iz) of a lattice move action's target."""
        tx, ty, _ = self.target_shape
        izy, jx = divmod(action, tx)
        jz, jy = divmod(izy, ty)
        return jx + 1, jy + 1, jz + 1

    def move_action(self, ix: int, iy: int, iz: int) -> int:
        """The lattice move action whose target is the interior point (ix, iy, iz)."""
        tx, ty, _ = self.target_shape
        return ((iz - 1) * ty + (iy - 1)) * tx + (ix - 1)

    def relative_action(self, axis: int, sign: int) -> int:
        """The relative move one step along ``axis`` (0 x, 1 y, 2 z) in direction ``sign``."""
        return next(a for a, (ax, sg, _) in enumerate(RELATIVE_MOVES) if (ax, sg) == (axis, sign))

    @cached_property
    def _targets(self) -> tuple[Point, ...]:
        return tuple(self.point(*self.target_indices(a)) for a in range(self.n_moves))

    @cached_property
    def target_cells(self) -> tuple[int, ...]:
        """The gripper cell after each lattice move action (empty for relative moves,
        whose target depends on where the gripper is: see ``move_targets``)."""
        if self.relative:
            return ()
        return tuple(self.cell(*self.target_indices(a)) for a in range(self.n_moves))

    def target(self, action: int) -> Point:
        """Where a lattice move action goes (relative moves: ``move_target``)."""
        return self._targets[action]

    def is_move(self, action: int) -> bool:
        return 0 <= action < self.n_moves

    def label(self, action: int) -> str:
        """A readable name, e.g. ``move (-0.24, -0.08, 0.06)``, ``move +x`` or ``engage``."""
        if action == self.engage:
            return "engage"
        if action == self.disengage:
            return "disengage"
        if self.relative:
            return f"move {RELATIVE_MOVES[action][2]}"
        x, y, z = self.target(action)
        return f"move ({x:.2f}, {y:.2f}, {z:.2f})"

    @cached_property
    def labels(self) -> tuple[str, ...]:
        return tuple(self.label(a) for a in range(self.n_actions))
