"""The discrete physical state and its single-integer encoding (as Gymnasium's Taxi does).

Between actions every body is at rest at an exactly known place, so the state
below *is* the physical state of every non-terminal step:

* the gripper's lattice cell and whether it is engaged (the report's state);
* where the object is: standing at a lattice xy, held (with the grasp height,
  which fixes where the held object hangs), or one of the terminal outcomes;
* whether the object was already grasped this episode. The report's state
  leaves this out, but reward rule 6 (+5 the *first* time) depends on it, so
  without it the same observation and action could give +5 or -1.

Terminal codes carry no object position (slot 0, grasped False).
The bin's pose never appears: any contact with it ends the episode, so in every
non-terminal state it stands untouched where the layout put it. With a random
bin the state holds which of the layout set's bin positions that is (its *slot*;
always 0 with a fixed bin, so the default scene's observations are unchanged).
Where the object started needs no field: until it is first grasped the
standing object's xy says so, and afterwards nothing depends on it.
"""

from __future__ import annotations

import dataclasses
from functools import cached_property
from typing import NamedTuple

from uarm_tui.sim.interface import TERMINAL_PLACES, Place, StateInfo
from uarm_tui.sim.lattice import Lattice

# the old module-level names, kept for existing imports (prefer ``Place``)
STANDING = Place.STANDING
HELD = Place.HELD
IN_BIN = Place.IN_BIN
TOPPLED = Place.TOPPLED
OUTSIDE = Place.OUTSIDE
BIN_DISPLACED = Place.BIN_DISPLACED


class ArmState(NamedTuple):
    """One discrete state. ``slot`` is the object's xy cell when standing, the grasp
    level (1 = one step above the object's base) when held, and 0 otherwise;
    ``bin`` is the bin's slot in the scene's layout set."""

    gripper: int
    engaged: bool
    place: Place
    slot: int
    grasped: bool
    bin: int = 0

    @property
    def terminal(self) -> bool:
        return self.place in TERMINAL_PLACES

    @property
    def holding(self) -> bool:
        return self.place == Place.HELD


@dataclasses.dataclass(frozen=True)
class StateCodec:
    """``encode``/``decode`` between :class:`ArmState` and ``0 <= obs < n``.

    ``obs = ((bin * n_cells + gripper_cell) * 2 + engaged) * n_object_codes + object_code``
    where the object code is ``xy * 2 + grasped`` for a standing object, then one
    code per grasp level for a held object, then one per terminal outcome, and
    ``bin`` is the bin's slot (0 with one bin position).
    """

    lattice: Lattice
    n_bins: int = 1

    @cached_property
    def grasp_levels(self) -> int:
        return self.lattice.grasp_levels

    @cached_property
    def n_object_codes(self) -> int:
        return 2 * self.lattice.n_xy + self.grasp_levels + len(TERMINAL_PLACES)

    @cached_property
    def n(self) -> int:
        return self.n_bins * self.lattice.n_cells * 2 * self.n_object_codes

    @cached_property
    def n_cells(self) -> int:
        return self.lattice.n_cells

    def object_code(self, s: ArmState) -> int:
        standing = 2 * self.lattice.n_xy
        if s.place == Place.STANDING:
            return s.slot * 2 + int(s.grasped)
        if s.place == Place.HELD:
            return standing + s.slot - 1
        return standing + self.grasp_levels + TERMINAL_PLACES.index(s.place)

    def encode(self, s: ArmState) -> int:
        cell = s.bin * self.n_cells + s.gripper
        return (cell * 2 + int(s.engaged)) * self.n_object_codes + self.object_code(s)

    def decode(self, obs: int) -> ArmState:
        if not 0 <= obs < self.n:
            raise ValueError(f"observation {obs} is outside [0, {self.n})")
        rest, code = divmod(int(obs), self.n_object_codes)
        cell, engaged = divmod(rest, 2)
        bin_slot, gripper = divmod(cell, self.n_cells)
        standing = 2 * self.lattice.n_xy
        if code < standing:
            xy, grasped = divmod(code, 2)
            return ArmState(gripper, bool(engaged), Place.STANDING, xy, bool(grasped), bin_slot)
        code -= standing
        if code < self.grasp_levels:
            return ArmState(gripper, bool(engaged), Place.HELD, code + 1, True, bin_slot)
        place = TERMINAL_PLACES[code - self.grasp_levels]
        return ArmState(gripper, bool(engaged), place, 0, False, bin_slot)

    def describe(self, s: ArmState) -> StateInfo:
        """The decoded state as plain, immutable data (for ``info`` and replays)."""
        lat = self.lattice
        out: StateInfo = {
            "gripper": lat.cell_point(s.gripper),
            "gripper_cell": lat.cell_indices(s.gripper),
            "engaged": s.engaged,
            "object": s.place,
            "grasped_before": s.grasped,
        }
        if s.place == Place.STANDING:
            out["object_xy"] = lat.xy_point(s.slot)
        if s.place == Place.HELD:
            out["grasp_level"] = s.slot
        if self.n_bins > 1:
            out["bin_slot"] = s.bin
        return out
