"""The feature observation: a fixed-length float vector for learners that generalise.

Its 23 components and their scaling: docs/simulator.md, "The feature observation"."""

from __future__ import annotations

import dataclasses
from functools import cached_property

import numpy as np

from uarm_tui.sim.interface import FEATURE_NAMES, TERMINAL_PLACES, Place
from uarm_tui.sim.lattice import Lattice
from uarm_tui.sim.layouts import XY
from uarm_tui.sim.state import ArmState

PLACES: tuple[Place, ...] = (Place.STANDING, Place.HELD, *TERMINAL_PLACES)  # the one-hot's order
N_FEATURES = len(FEATURE_NAMES)


def _scaled_index(i: float, n: int) -> float:
    return 0.0 if n <= 1 else 2.0 * i / (n - 1) - 1.0


def _scaled_offset(d: float, n: int) -> float:
    """``d`` lattice steps as ``d / (1 + |d|)``: in (-1, 1), one step is half the
    range and far offsets saturate, so what matters for a grasp (0 against 1 step)
    is a large difference, not a 1/(n-1) sliver of it."""
    return d / (1.0 + abs(d))


@dataclasses.dataclass(frozen=True)
class FeatureView:
    """Maps an :class:`ArmState` to its feature vector (``float32``, length
    :data:`N_FEATURES`); ``bins`` are the layout set's bin centres in metres."""

    lattice: Lattice
    bins: tuple[XY, ...]

    @cached_property
    def grasp_levels(self) -> int:
        return self.lattice.grasp_levels

    @cached_property
    def _bin_indices(self) -> tuple[tuple[float, float], ...]:
        """Each bin centre in (fractional) lattice indices."""
        lat = self.lattice
        (x0, _), (y0, _), _ = lat.scene.ranges()
        step = lat.scene.step
        return tuple(((bx - x0) / step, (by - y0) / step) for bx, by in self.bins)

    def features(self, s: ArmState) -> np.ndarray:
        out = np.zeros(N_FEATURES, dtype=np.float32)
        out[4 + PLACES.index(s.place)] = 1.0
        lat = self.lattice
        nx, ny, nz = lat.shape
        ix, iy, iz = lat.cell_indices(s.gripper)
        bx, by = self._bin_indices[s.bin]
        if s.terminal:
            out[0:4] = (_scaled_index(ix, nx), _scaled_index(iy, ny), _scaled_index(iz, nz), float(s.engaged))
            out[14:16] = (_scaled_index(bx, nx), _scaled_index(by, ny))
            return out
        if s.place == Place.STANDING:
            ox, oy = lat.xy_indices(s.slot)
            odx, ody, odz = ox - ix, oy - iy, -iz
        else:  # held: it hangs where the gripper is
            ox, oy = ix, iy
            odx = ody = odz = 0
        out[0:4] = (_scaled_index(ix, nx), _scaled_index(iy, ny), _scaled_index(iz, nz), float(s.engaged))
        out[10] = float(s.grasped)
        out[11] = s.slot / self.grasp_levels if s.place == Place.HELD and self.grasp_levels else 0.0
        out[12:16] = (_scaled_index(ox, nx), _scaled_index(oy, ny), _scaled_index(bx, nx), _scaled_index(by, ny))
        out[16:19] = (_scaled_offset(odx, nx), _scaled_offset(ody, ny), _scaled_offset(odz, nz))
        out[19:23] = (
            _scaled_offset(bx - ix, nx), _scaled_offset(by - iy, ny),
            _scaled_offset(bx - ox, nx), _scaled_offset(by - oy, ny),
        )
        return out
