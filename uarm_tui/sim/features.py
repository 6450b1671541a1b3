"""The feature observation: a fixed-length float vector for learners that generalise.

With ``[scene] observation = "features"`` an agent sees a ``Box`` of
:data:`FEATURE_NAMES` floats instead of one integer. The vector is a function of
the full discrete state (:class:`ArmState`), so the environment stays exactly as
Markov as with the absolute view: two states with the same vector are the same
state. Every component lies in [-1, 1]:

====  ==========================  ==================================================
 #    name                         value
====  ==========================  ==================================================
0-2   gripper_x, _y, _z            the gripper's lattice indices, scaled to [-1, 1]
3     engaged                      1 closed, 0 open
4-9   standing, held, in_bin,      one-hot: where the object is
      toppled, outside,
      bin_displaced
10    grasped_before               1 once the object was grasped this episode
11    grasp_level                  the held object's grasp level / the highest one
12-13 object_x, _y                 the standing object's xy (a held one: the
                                   gripper's), scaled to [-1, 1]; 0 when terminal
14-15 bin_x, _y                    the bin's centre, scaled to [-1, 1]
16-18 object_dx, _dy, _dz          object minus gripper in lattice steps ``d``,
                                   as ``d / (1 + |d|)`` (z: from the tip to the
                                   object's base); 0 when held or terminal
19-20 bin_dx, _dy                  bin centre minus gripper, scaled the same way
21-22 bin_from_object_dx, _dy      bin centre minus object, scaled the same way
====  ==========================  ==================================================

Scaling: an index ``i`` of ``n`` points maps to ``2 i / (n - 1) - 1``; a
difference of ``d`` steps maps to ``d / (1 + |d|)`` (one step is a large
difference, far is saturated: a grasp needs 0 against 1, never 7 against 8); a
bin centre (which may sit between lattice points) is scaled like an index. A terminal state keeps its
one-hot place, the gripper, the grip and the bin (what its state code holds), so
the vector names its state exactly, terminal states included.
"""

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


def _unscaled_index(v: float, n: int) -> int:
    """The index ``i`` whose :func:`_scaled_index` is ``v`` (float32 rounding undone)."""
    return 0 if n <= 1 else int(round((v + 1.0) * (n - 1) / 2.0))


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

    def state_of(self, x: np.ndarray) -> ArmState:
        """The state whose feature vector ``x`` is (the vector names its state exactly)."""
        lat = self.lattice
        nx, ny, nz = lat.shape
        ix, iy, iz = (_unscaled_index(float(x[i]), n) for i, n in enumerate((nx, ny, nz)))
        place = PLACES[int(np.argmax(x[4:4 + len(PLACES)]))]
        scaled_bin = (float(x[14]), float(x[15]))
        bins = [(_scaled_index(bx, nx), _scaled_index(by, ny)) for bx, by in self._bin_indices]
        b = min(range(len(bins)), key=lambda k: abs(bins[k][0] - scaled_bin[0]) + abs(bins[k][1] - scaled_bin[1]))
        engaged = bool(x[3] == 1.0)
        cell = lat.cell(ix, iy, iz)
        if place in TERMINAL_PLACES:
            return ArmState(cell, engaged, place, 0, False, b)
        if place == Place.HELD:
            slot = int(round(float(x[11]) * self.grasp_levels))
        else:
            slot = lat.xy_cell(_unscaled_index(float(x[12]), nx), _unscaled_index(float(x[13]), ny))
        return ArmState(cell, engaged, place, slot, bool(x[10] == 1.0), b)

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
