"""The feature observation: a fixed-length float vector for learners that generalise.

The layout, its scaling and the inverse (``FeatureView.state_of``): docs/simulator.md, "The feature observation: observation = features"."""

from __future__ import annotations

import dataclasses
from functools import cached_property

import numpy as np

from uarm_tui.sim.interface import FEATURE_NAMES, TERMINAL_PLACES, Place
from uarm_tui.sim.lattice import Lattice
from uarm_tui.sim.layouts import XY, drop_points
from uarm_tui.sim.state import ArmState

PLACES: tuple[Place, ...] = (Place.STANDING, Place.HELD, *TERMINAL_PLACES)  # the one-hot's order
N_FEATURES = len(FEATURE_NAMES)
AT = {name: i for i, name in enumerate(FEATURE_NAMES)}  # each component's index: FEATURE_NAMES alone decides


def _span(first: str, last: str) -> slice:
    """The components from ``first`` to ``last``, both included."""
    return slice(AT[first], AT[last] + 1)


GRIPPER = _span("gripper_x", "engaged")  # x, y, z, engaged
ONE_HOT = _span(str(PLACES[0]), str(PLACES[-1]))
OBJECT_AND_BIN = _span("object_x", "bin_y")
BIN = _span("bin_x", "bin_y")
OBJECT_OFFSET = _span("object_dx", "object_dz")
BIN_OFFSETS = _span("bin_dx", "bin_from_object_dy")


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
    # a uniform object's start centre by bin slot (``SceneModel.standing_xy``): until its first
    # grasp the object's features are its continuous position, not a lattice xy
    objects: dict[int, XY] | None = None

    @cached_property
    def target_offsets(self) -> bool:
        """``scene.offsets = "target"``: offsets in whole steps to where the gripper
        acts (docs/simulator.md, "The feature observation")."""
        return self.lattice.scene.offsets == "target"

    @cached_property
    def grasp_levels(self) -> int:
        return self.lattice.grasp_levels

    @cached_property
    def _bin_indices(self) -> tuple[tuple[float, float], ...]:
        """Each bin centre in (fractional) lattice indices."""
        (x0, _), (y0, _), _ = self.lattice.scene.ranges()
        step = self.lattice.scene.step
        return tuple(((bx - x0) / step, (by - y0) / step) for bx, by in self.bins)

    @cached_property
    def _bin_targets(self) -> tuple[tuple[float, float], ...]:
        """Where the bin offsets point, by bin slot: the centre, or with
        ``scene.offsets = "target"`` the drop point nearest it (in whole lattice
        indices; the bin's own position stays in ``bin_x``, ``bin_y``)."""
        if not self.target_offsets:
            return self._bin_indices
        scene = self.lattice.scene
        (x0, _), (y0, _), _ = scene.ranges()
        out = []
        for (bx, by), centre in zip(self.bins, self._bin_indices):
            points = drop_points(scene, (bx, by))
            if not points:  # no drop point: nothing to aim at, the centre is as good as any
                out.append(centre)
                continue
            px, py = min(points, key=lambda p: ((p[0] - bx) ** 2 + (p[1] - by) ** 2, p))
            out.append((float(round((px - x0) / scene.step)), float(round((py - y0) / scene.step))))
        return tuple(out)

    @cached_property
    def _scaled_bins(self) -> tuple[tuple[float, float], ...]:
        """Each bin centre as its ``bin_x``, ``bin_y`` components (``state_of`` matches them)."""
        nx, ny, _ = self.lattice.shape
        return tuple((_scaled_index(bx, nx), _scaled_index(by, ny)) for bx, by in self._bin_indices)

    def _indices(self, p: XY) -> tuple[float, float]:
        """A uniform object's centre in (fractional) lattice indices, rounded: no
        float dust on a lattice point (the bins keep their unrounded indices, which
        the lattice scenes' recorded runs were made with)."""
        (x0, _), (y0, _), _ = self.lattice.scene.ranges()
        step = self.lattice.scene.step
        return (round((p[0] - x0) / step, 9), round((p[1] - y0) / step, 9))

    def gripper_cells(self, x: np.ndarray) -> np.ndarray:
        """The gripper's cell in each feature vector of ``x`` (one vector or a 2-D batch):
        its lattice indices undone from the scaling, as ``state_of`` reads them."""
        half, top, strides = self._cell_scaling
        g = np.asarray(x, dtype=np.float64)[..., GRIPPER.start:GRIPPER.start + 3]
        return np.clip(np.rint((g + 1.0) * half), 0, top).astype(np.int64) @ strides

    @cached_property
    def _cell_scaling(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per axis: (n - 1) / 2 (index from scaled value), the last index, the cell stride."""
        nx, ny, nz = self.lattice.shape
        shape = np.array([nx, ny, nz], dtype=np.float64)
        return (shape - 1.0) / 2.0, shape - 1.0, np.array([ny * nz, nz, 1], dtype=np.int64)

    def state_of(self, x: np.ndarray) -> ArmState:
        """The state whose feature vector ``x`` is (the vector names its state exactly)."""
        lat = self.lattice
        nx, ny, nz = lat.shape
        ix, iy, iz = (_unscaled_index(float(x[AT[k]]), n) for k, n in zip(("gripper_x", "gripper_y", "gripper_z"), (nx, ny, nz)))
        place = PLACES[int(np.argmax(x[ONE_HOT]))]
        scaled_bin = (float(x[AT["bin_x"]]), float(x[AT["bin_y"]]))
        bins = self._scaled_bins
        b = min(range(len(bins)), key=lambda k: abs(bins[k][0] - scaled_bin[0]) + abs(bins[k][1] - scaled_bin[1]))
        engaged = bool(x[AT["engaged"]] == 1.0)
        cell = lat.cell(ix, iy, iz)
        if place in TERMINAL_PLACES:
            return ArmState(cell, engaged, place, 0, False, b)
        if place == Place.HELD:
            slot = int(round(float(x[AT["grasp_level"]]) * self.grasp_levels))
        else:
            slot = lat.xy_cell(_unscaled_index(float(x[AT["object_x"]]), nx), _unscaled_index(float(x[AT["object_y"]]), ny))
        return ArmState(cell, engaged, place, slot, bool(x[AT["grasped_before"]] == 1.0), b)

    def positions(self, x: np.ndarray) -> tuple[XY, XY]:
        """The object's and the bin's centres (m) a vector names: what a uniform
        scene's vector carries beyond ``state_of`` (the object's is meaningful
        while it stands, not yet grasped)."""
        lat = self.lattice
        nx, ny, _ = lat.shape
        (x0, _), (y0, _), _ = lat.scene.ranges()
        step = lat.scene.step

        def back(name: str, lo: float, n: int) -> float:
            return lo + (float(x[AT[name]]) + 1.0) * (n - 1) / 2.0 * step

        return (back("object_x", x0, nx), back("object_y", y0, ny)), (back("bin_x", x0, nx), back("bin_y", y0, ny))

    def features(self, s: ArmState) -> np.ndarray:
        out = np.zeros(N_FEATURES, dtype=np.float32)
        out[ONE_HOT.start + PLACES.index(s.place)] = 1.0
        lat = self.lattice
        nx, ny, nz = lat.shape
        ix, iy, iz = lat.cell_indices(s.gripper)
        bx, by = self._bin_indices[s.bin]
        if s.terminal:
            out[GRIPPER] = (_scaled_index(ix, nx), _scaled_index(iy, ny), _scaled_index(iz, nz), float(s.engaged))
            out[BIN] = (_scaled_index(bx, nx), _scaled_index(by, ny))
            return out
        if s.place == Place.STANDING:
            if self.objects is not None and not s.grasped:
                ox, oy = self._indices(self.objects[s.bin])  # type: ignore[assignment]
            else:
                ox, oy = lat.xy_indices(s.slot)
            tx, ty = (round(ox), round(oy)) if self.target_offsets else (ox, oy)  # its nearest lattice xy grasps it
            odx, ody, odz = tx - ix, ty - iy, -iz
        else:  # held: it hangs where the gripper is
            ox, oy = tx, ty = ix, iy
            odx = ody = odz = 0
        dbx, dby = self._bin_targets[s.bin]
        out[GRIPPER] = (_scaled_index(ix, nx), _scaled_index(iy, ny), _scaled_index(iz, nz), float(s.engaged))
        out[AT["grasped_before"]] = float(s.grasped)
        out[AT["grasp_level"]] = s.slot / self.grasp_levels if s.place == Place.HELD and self.grasp_levels else 0.0
        out[OBJECT_AND_BIN] = (_scaled_index(ox, nx), _scaled_index(oy, ny), _scaled_index(bx, nx), _scaled_index(by, ny))
        out[OBJECT_OFFSET] = (_scaled_offset(odx, nx), _scaled_offset(ody, ny), _scaled_offset(odz, nz))
        out[BIN_OFFSETS] = (
            _scaled_offset(dbx - ix, nx), _scaled_offset(dby - iy, ny),
            _scaled_offset(dbx - tx, nx), _scaled_offset(dby - ty, ny),
        )
        return out
