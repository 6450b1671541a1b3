"""The egocentric observation: what the gripper sees relative to itself, as one integer.

Where it is Markov and where not, and ``bin_sight``: docs/simulator.md, "observation = egocentric"."""

from __future__ import annotations

import dataclasses
from functools import cached_property

from uarm_tui.sim.interface import TERMINAL_PLACES, XY, Place
from uarm_tui.sim.lattice import Lattice
from uarm_tui.sim.state import ArmState


@dataclasses.dataclass(frozen=True)
class EgocentricView:
    """Encodes an :class:`ArmState` as its egocentric observation (many states, one
    observation: there is no ``decode``)."""

    lattice: Lattice
    bins: tuple[XY, ...]
    # a uniform bin's range of centres ((x min, x max), (y min, y max)): the digits then round
    # its offset to whole steps, over ranges that every layout of the scene shares
    bin_box: tuple[tuple[float, float], tuple[float, float]] | None = None

    @cached_property
    def grasp_levels(self) -> int:
        return self.lattice.grasp_levels

    @cached_property
    def n_places(self) -> int:
        return 2 + self.grasp_levels + len(TERMINAL_PLACES)

    @cached_property
    def _bin_fraction(self) -> tuple[float, float]:
        """Every bin position is a whole number of steps from the configured one,
        so its offset from any lattice xy has the same fractional part in steps."""
        lat = self.lattice
        if self.bin_box is not None:
            return (0.0, 0.0)
        bx, by = self.bins[0]
        return tuple(_frac((v - lat.scene.ranges()[a][0]) / lat.scene.step) for a, v in enumerate((bx, by)))  # type: ignore[return-value]

    def bin_offset(self, slot: int, ix: int, iy: int) -> tuple[int, int]:
        """The bin's centre from the gripper's xy, in whole lattice steps (after the
        fraction every bin shares)."""
        lat = self.lattice
        step = lat.scene.step
        (bx, by), (fx, fy) = self.bins[slot], self._bin_fraction
        return (
            int(round((bx - lat.coord(ix, 0)) / step - fx)),
            int(round((by - lat.coord(iy, 1)) / step - fy)),
        )

    def out_of_sight(self, slot: int, ix: int, iy: int) -> bool:
        """Is the bin's centre more than ``bin_sight`` steps from the gripper along x
        or y (never, with ``bin_sight = 0``)?"""
        lat = self.lattice
        reach = lat.scene.bin_sight
        if not reach:
            return False
        bx, by = self.bins[slot]
        far = max(abs(bx - lat.coord(ix, 0)), abs(by - lat.coord(iy, 1)))
        return far > reach * lat.scene.step + 1e-9

    @cached_property
    def _bin_ranges(self) -> tuple[tuple[int, int], tuple[int, int]]:
        nx, ny, _ = self.lattice.shape
        if self.bin_box is not None:
            lat, step = self.lattice, self.lattice.scene.step
            (x0, x1), (y0, y1) = self.bin_box
            xs = [int(round((b - lat.coord(ix, 0)) / step)) for b in (x0, x1) for ix in range(nx)]
            ys = [int(round((b - lat.coord(iy, 1)) / step)) for b in (y0, y1) for iy in range(ny)]
            return (min(xs), max(xs)), (min(ys), max(ys))
        xs = [self.bin_offset(k, ix, 0)[0] for k in range(len(self.bins)) for ix in range(nx)]
        ys = [self.bin_offset(k, 0, iy)[1] for k in range(len(self.bins)) for iy in range(ny)]
        return (min(xs), max(xs)), (min(ys), max(ys))

    @cached_property
    def radices(self) -> tuple[int, ...]:
        """The digits, most significant first: place, object dx, dy, bin dx, dy,
        height, x edges, y edges, grip."""
        nx, ny, nz = self.lattice.shape
        (bx0, bx1), (by0, by1) = self._bin_ranges
        return (self.n_places, 2 * nx - 1, 2 * ny - 1, bx1 - bx0 + 2, by1 - by0 + 1, nz, 4, 4, 2)

    @cached_property
    def n(self) -> int:
        out = 1
        for r in self.radices:
            out *= r
        return out

    def place_digit(self, s: ArmState) -> int:
        if s.place == Place.STANDING:
            return int(s.grasped)
        if s.place == Place.HELD:
            return 1 + s.slot
        return 2 + self.grasp_levels + TERMINAL_PLACES.index(s.place)

    def edges(self, i: int, n: int) -> int:
        """Bit 0: the step to i - 1 leaves the lattice (blocked); bit 1: the step to i + 1 does."""
        return int(i == 0) | int(i == n - 1) << 1

    def digits(self, s: ArmState) -> tuple[int, ...]:
        place = self.place_digit(s)
        if s.terminal:
            return (place, 0, 0, 0, 0, 0, 0, 0, 0)
        lat = self.lattice
        nx, ny, _ = lat.shape
        ix, iy, iz = lat.cell_indices(s.gripper)
        if s.place == Place.STANDING:
            ox, oy = lat.xy_indices(s.slot)
            odx, ody = ox - ix + nx - 1, oy - iy + ny - 1
        else:
            odx, ody = nx - 1, ny - 1  # held: it is where the gripper is
        (bx0, bx1), (by0, _) = self._bin_ranges
        bdx, bdy = self.bin_offset(s.bin, ix, iy)
        if not s.holding and self.out_of_sight(s.bin, ix, iy):
            bdx, bdy = bx1 + 1, by0  # out of sight: one code
        return (place, odx, ody, bdx - bx0, bdy - by0, iz, self.edges(ix, nx), self.edges(iy, ny), int(s.engaged))

    def within(self, digits: tuple[int, ...], reach: int) -> tuple[int, ...]:
        """``digits`` with a standing object's offset clipped to ``reach`` steps along
        each axis: beyond it only its direction is seen (what one move can touch is a
        step away; the rest is navigation, which values learn without trying every
        pair at every distance). A held object's digits and a terminal state's are unchanged."""
        place, odx, ody = digits[0], digits[1], digits[2]
        if place >= 2:  # held (the offset is already 0) or terminal
            return digits
        nx, ny, _ = self.lattice.shape
        cx, cy = nx - 1, ny - 1
        odx = cx + max(-reach, min(reach, odx - cx))
        ody = cy + max(-reach, min(reach, ody - cy))
        return (place, odx, ody, *digits[3:])

    def observe(self, s: ArmState) -> int:
        out = 0
        for digit, radix in zip(self.digits(s), self.radices):
            out = out * radix + digit
        return out

    def split(self, obs: int) -> tuple[int, ...]:
        """The digits of ``obs`` (for drawings and tests)."""
        if not 0 <= obs < self.n:
            raise ValueError(f"observation {obs} is outside [0, {self.n})")
        out = []
        for radix in reversed(self.radices):
            obs, d = divmod(obs, radix)
            out.append(d)
        return tuple(reversed(out))

    def describe(self, obs: int) -> str:
        """E.g. ``object 2 +x 1 -y, bin 5 +x 0 y, height 3, open``."""
        place, odx, ody, bdx, bdy, iz, _, _, engaged = self.split(obs)
        nx, ny, _ = self.lattice.shape
        (bx0, _), (by0, _) = self._bin_ranges
        grip = "closed" if engaged else "open"
        if place >= 2 + self.grasp_levels:
            return str(TERMINAL_PLACES[place - 2 - self.grasp_levels])
        where = "held" if place >= 2 else f"object {_steps(odx - nx + 1, 'x')} {_steps(ody - ny + 1, 'y')}"
        return f"{where}, bin {_steps(bdx + bx0, 'x')} {_steps(bdy + by0, 'y')}, height {iz}, {grip}"


def _frac(v: float) -> float:
    f = v - round(v)
    return 0.0 if abs(f) < 1e-6 else f


def _steps(d: int, axis: str) -> str:
    return f"{abs(d)} {'+' if d > 0 else '-' if d < 0 else ''}{axis}"
