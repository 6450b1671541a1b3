"""The numbers behind the Q-value heatmap, laid out on the lattice (no drawing here).

Two views of a learner's values (any :class:`~uarm_tui.learn.values.LearnedValues`):

* ``action_view``: the Q-values of one state, the move actions placed at their
  target on the lattice (one panel per height level, x across, y up) plus the
  two grip actions; with relative moves (``[scene] actions = "relative"``) a
  *compass* instead: the x/y steps around the gripper (+y up, -y down, -x left,
  +x right), up and down, and the two grip actions;
* ``position_view``: for the current object status and grip state, the best
  value ``max_a Q`` with the gripper at every lattice cell: where the arm
  "wants" to go.

The widget draws a :class:`HeatmapData`; tests read it directly.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Collection, Sequence

import numpy as np

from uarm_tui.learn.values import LearnedValues
from uarm_tui.ui.models.many_values import best_values
from uarm_tui.sim.factory import ArmState, Lattice, StateCodec
from uarm_tui.sim.interface import RELATIVE_MOVES, Place

ACTIONS, POSITIONS = "actions", "positions"
GRID, COMPASS = "grid", "compass"  # how the widget lays the panels out
# the compass's panels: which relative move sits where (by its RELATIVE_MOVES label)
COMPASS_XY = (("+y",), ("-x", "+x"), ("-y",))  # rows of the x/y panel, seen from above
COMPASS_Z = (("up",), ("down",))


@dataclasses.dataclass(frozen=True)
class HeatCell:
    """One coloured cell; ``value`` is None when there is nothing to show (a state never visited)."""

    key: int
    label: str
    value: float | None


@dataclasses.dataclass(frozen=True)
class HeatPanel:
    """A grid of cells, ``rows[0]`` drawn at the top."""

    title: str
    rows: tuple[tuple[HeatCell, ...], ...]


@dataclasses.dataclass(frozen=True)
class HeatmapData:
    view: str
    title: str
    panels: tuple[HeatPanel, ...]
    extras: tuple[HeatCell, ...] = ()
    best: int | None = None  # key of the greedy action / the best position
    chosen: int | None = None  # key of the action actually taken (replays)
    current: int | None = None  # key of the gripper's own cell (position view)
    note: str = ""
    shape: str = GRID  # GRID: panels of cells side by side; COMPASS: the relative moves around the gripper
    blocked: tuple[int, ...] = ()  # compass: the moves that cannot leave the gripper's cell

    def cells(self) -> list[HeatCell]:
        return [c for p in self.panels for row in p.rows for c in row] + list(self.extras)

    def cell(self, key: int) -> HeatCell:
        for c in self.cells():
            if c.key == key:
                return c
        raise KeyError(key)

    def value_range(self) -> tuple[float, float] | None:
        vals = [c.value for c in self.cells() if c.value is not None]
        return (min(vals), max(vals)) if vals else None

    def without_values(self) -> "HeatmapData":
        """The same cells with nothing in them (a person's replay has no Q-values to show,
        only the zeros it was recorded with), and no greedy choice to mark."""
        def blank(c: HeatCell) -> HeatCell:
            return dataclasses.replace(c, value=None)

        panels = tuple(dataclasses.replace(p, rows=tuple(tuple(blank(c) for c in row) for row in p.rows)) for p in self.panels)
        return dataclasses.replace(self, panels=panels, extras=tuple(blank(c) for c in self.extras), best=None)


def greedy_index(values: Sequence[float]) -> int:
    """The test policy's choice: the first highest value (as ``np.argmax``)."""
    best = max(values)
    return list(values).index(best)


def action_view(
    lattice: Lattice, values: Sequence[float], title: str, chosen: int | None = None, note: str = "",
    blocked: Collection[int] = (), best: int | None = None,
) -> HeatmapData:
    """The Q-values of one state, moves laid out at their targets (relative moves:
    as a compass, see :func:`compass_view`; ``blocked`` names the moves that
    cannot leave the gripper's cell); ``best``, the test policy's action (None:
    the first highest value; a learner that skips blocked moves passes its own)."""
    if lattice.relative:
        return compass_view(lattice, values, title, chosen, note, blocked, best)
    tx, ty, tz = lattice.target_shape
    panels = []
    for jz in range(tz):
        iz = jz + 1
        rows = []
        for iy in reversed(range(1, ty + 1)):
            rows.append(tuple(
                HeatCell(a, lattice.label(a), float(values[a]))
                for a in (lattice.move_action(ix, iy, iz) for ix in range(1, tx + 1))
            ))
        panels.append(HeatPanel(f"z={lattice.coord(iz, 2):.2f}", tuple(rows)))
    extras = tuple(HeatCell(a, lattice.label(a), float(values[a])) for a in (lattice.engage, lattice.disengage))
    return HeatmapData(ACTIONS, title, tuple(panels), extras, greedy_index(values) if best is None else best, chosen, None, note)


def compass_view(
    lattice: Lattice, values: Sequence[float], title: str, chosen: int | None = None, note: str = "",
    blocked: Collection[int] = (), best: int | None = None,
) -> HeatmapData:
    """The eight Q-values of a relative-move state: panel ``x/y`` (rows +y; -x, +x;
    -y, as seen from above), panel ``height`` (up; down), the grip actions as extras.
    A blocked move keeps its value (the table has one) and says so in its label."""
    by_name = {name: a for a, (_, _, name) in enumerate(RELATIVE_MOVES)}

    def cell(a: int) -> HeatCell:
        label = lattice.label(a) + (" (blocked here)" if a in blocked else "")
        return HeatCell(a, label, float(values[a]))

    def panel(title: str, rows: tuple[tuple[str, ...], ...]) -> HeatPanel:
        return HeatPanel(title, tuple(tuple(cell(by_name[n]) for n in row) for row in rows))

    panels = (panel("x/y (from above)", COMPASS_XY), panel("height", COMPASS_Z))
    extras = tuple(cell(a) for a in (lattice.engage, lattice.disengage))
    return HeatmapData(
        ACTIONS, title, panels, extras, greedy_index(values) if best is None else best, chosen, None, note, COMPASS,
        tuple(sorted(blocked)),
    )


def _same(code: int) -> int:
    return code


def position_view(
    lattice: Lattice, codec: StateCodec, values: LearnedValues, state: ArmState, title: str,
    observe: Callable[[int], Any] = _same, own: Sequence[float] | None = None,
) -> HeatmapData:
    """``max_a Q`` with the gripper at every cell, everything else as in ``state``:
    the value at a cell is the best of ``values.action_values(observe(code))`` of
    the state with the gripper there (``observe``: the env's, state code to
    observation; the identity for absolute observations).

    Cells with nothing learnt (``has_values`` false: a table's unvisited row, at
    ``q_init`` only because nothing was learnt there) show no value. The cells are
    read in one call where the values batch (a network: one forward pass,
    :mod:`~uarm_tui.ui.models.many_values`); ``own``: the values of ``state`` itself
    already read one state at a time (the action view's), used at the gripper's own
    cell, so ``@`` shows exactly the best of the action view."""
    nx, ny, nz = lattice.shape
    cells = [lattice.cell(ix, iy, iz) for iz in range(nz) for iy in reversed(range(ny)) for ix in range(nx)]  # drawing order
    others = [c for c in cells if own is None or c != state.gripper]
    read = iter(best_values(values, [observe(codec.encode(state._replace(gripper=c))) for c in others]))
    own_obs = observe(codec.encode(state))
    own_best = None if own is None else (float(max(own)) if values.has_values(own_obs) else None)
    if own_best is not None and values.blocked is not None:  # skip_blocked: the best move that can be made
        own_best = float(np.max(np.where(values.blocked(own_obs), -np.inf, np.asarray(own, dtype=np.float64))))
    best_key, best_val = None, None
    panels = []
    at = 0
    for iz in range(nz):
        rows = []
        for iy in reversed(range(ny)):
            row = []
            for ix in range(nx):
                cell = cells[at]
                at += 1
                value = own_best if own is not None and cell == state.gripper else next(read)
                if value is not None and (best_val is None or value > best_val):
                    best_key, best_val = cell, value
                row.append(HeatCell(cell, _cell_label(lattice, cell), value))
            rows.append(tuple(row))
        panels.append(HeatPanel(f"z={lattice.coord(iz, 2):.2f}", tuple(rows)))
    return HeatmapData(POSITIONS, title, tuple(panels), (), best_key, None, state.gripper)


def _cell_label(lattice: Lattice, cell: int) -> str:
    x, y, z = lattice.cell_point(cell)
    return f"gripper at ({x:.2f}, {y:.2f}, {z:.2f})"


def describe_state(codec: StateCodec, state: ArmState, standing: Callable[[ArmState], tuple[float, float]] | None = None) -> str:
    """A short name for the grip/object situation a position view holds fixed:
    ``open · object at (-0.30, -0.10)``, ``holding (grasp level 1)``. ``standing``:
    the model's ``standing_xy`` (a uniform object stands off the lattice until its
    first grasp: then its position to the millimetre)."""
    if state.holding:
        return f"holding the object (grasp level {state.slot})"
    grip = "engaged, empty" if state.engaged else "open"
    if state.place == Place.STANDING:
        lattice_xy = codec.lattice.xy_point(state.slot)
        x, y = lattice_xy if standing is None else standing(state)
        places = 2 if (x, y) == lattice_xy else 3
        obj = f"object at ({x:.{places}f}, {y:.{places}f})" + (", grasped before" if state.grasped else "")
    else:
        obj = f"object {state.place}"
    return f"{grip} · {obj}"


@dataclasses.dataclass(frozen=True)
class HeatViews:
    """Both views of one moment of the table, built where the table lives (the
    training worker) and handed to the screen: frozen, so the screen never reads
    the live table while the worker changes it."""

    actions: HeatmapData
    positions: HeatmapData

    def of(self, view: str) -> HeatmapData:
        return self.positions if view == POSITIONS else self.actions


def heat_views(
    lattice: Lattice, codec: StateCodec, values: LearnedValues, code: int, title: str,
    observe: Callable[[int], Any] = _same, view=None, standing: Callable[[ArmState], tuple[float, float]] | None = None,
) -> HeatViews:
    """The action view of the state ``code`` (a state code, not an observation)
    and the position view of its situation. ``observe`` maps a state code to the
    observation the values are read at (``env.observe``); ``view`` is the env's
    egocentric view (``env.view``, None for absolute observations), whose
    description of the observation the action view's note adds; ``standing`` places
    a standing object (``describe_state``)."""
    state = codec.decode(code)
    obs = observe(code)
    situation = describe_state(codec, state, standing)
    seen = situation if view is None else f"{situation} · sees: {view.describe(obs)}"
    note = seen if values.has_values(obs) else f"{seen} (not visited yet)"
    blocked = lattice.blocked_moves(state.gripper)
    here = values.action_values(obs).tolist()  # one state, read as the learner reads it (its greedy mark is the test policy's)
    skip = values.blocked  # skip_blocked: the test policy's mark leaves the blocked moves out
    best = None if skip is None else int(np.argmax(np.where(skip(obs), -np.inf, np.asarray(here, dtype=np.float64))))
    actions = action_view(lattice, here, f"Q of each action · {title}", note=note, blocked=blocked, best=best)
    positions = position_view(lattice, codec, values, state, "best Q at each gripper position (@ gripper, * best)", observe, here)
    return HeatViews(actions, dataclasses.replace(positions, note=situation))
