"""The Pymunk world: a top-down plane with discrete heights ("2D plus height").

``World.move`` simulates one move: swept queries first, a resolving run at a contact (docs/simulator.md, "The physics")."""

from __future__ import annotations

import dataclasses
import functools
import math

from uarm_tui.sim.bodies import BodyPlan
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.layouts import XY, fits_in_opening, touches_bin
from uarm_tui.sim.moves import H_EPS, Point, height_windows, move_schedule, straight_path, thinned
from uarm_tui.sim.probe import Probe
from uarm_tui.sim.rig import Rig

__all__ = ["World", "MoveResult", "fits_in_opening", "touches_bin", "height_windows", "move_schedule"]


@dataclasses.dataclass(frozen=True)
class MoveResult:
    """What a move did. Positions in metres; ``path`` is the gripper as the physics
    substeps saw it, thinned to at most ``MAX_PATH_POINTS`` points."""

    path: tuple[Point, ...]
    knocked: bool
    bin_hit: bool
    object_xy: tuple[float, float] | None
    bin_pose: tuple[float, float, float]


class World:
    """Simulates moves for one scene. Contacts are detected by swept queries
    (:class:`~uarm_tui.sim.probe.Probe`; ``detect="stepped"``: by stepping a
    reusable contact-detecting :class:`~uarm_tui.sim.rig.Rig`, gripper empty /
    holding, every substep, as before); a fresh resolving rig is built whenever a
    contact occurs. All are built from one :class:`~uarm_tui.sim.bodies.BodyPlan`.
    ``full_runs`` counts the resolving runs, ``stepped_checks`` the moves the
    stepped detection ran for (the ``detect="swept"`` fallback, see :meth:`move`)."""

    def __init__(self, scene: SceneConfig, detect: str = "swept") -> None:
        if detect not in ("swept", "stepped"):
            raise ValueError(f"detect must be 'swept' or 'stepped', got {detect!r}")
        self.scene = scene
        self.detect = detect
        self._bodies = plan = BodyPlan.of(scene)
        self._fast = {holding: Rig(scene, holding, resolve=False, plan=plan) for holding in (False, True)}
        self._probe = Probe(scene, plan)
        b = scene.bin
        self.bin_home = (b.x, b.y, 0.0)
        self.full_runs = 0
        self.stepped_checks = 0

    def touches(self, start: Point, target: Point, engaged: bool, hang: float | None, object_xy: XY | None,
                bin_xy: XY | None = None) -> bool:
        """Whether the swept queries find a contact on this move (a superset of the
        contacts the stepped detection sees; the tests check both against
        independent geometry). The arguments are ``move``'s."""
        bin_xy = (self.scene.bin.x, self.scene.bin.y) if bin_xy is None else bin_xy
        surround = _surrounds(start, target, engaged, object_xy, self.scene.gripper.capture)
        if not surround and _starts_in_object(self.scene, start, object_xy):
            return True
        return self._swept(start, target, hang, object_xy, bin_xy, surround) is not None

    def _swept(self, start: Point, target: Point, hang: float | None, object_xy: XY | None, bin_xy: XY,
               surround: bool) -> float | None:
        """The swept queries' bound on the first contact (``None``: no contact)."""
        self._probe.place(object_xy, bin_xy)
        return self._probe.first_contact(start, target, hang, object_xy is not None, surround)

    def _stepped_first(
        self, start: Point, target: Point, holding: bool, hang: float | None, surround: bool,
        object_xy: tuple[float, float] | None, bin_xy: XY, keep: frozenset[int], n: int, dt: float,
    ) -> float | None:
        """The stepped detection: where along the move it first saw a contact
        (``None``: the move is contact-free)."""
        self.stepped_checks += 1
        rig = self._fast[holding]
        rig.place(start, object_xy, bin_xy)
        rig.hang, rig.surround = hang or 0.0, surround
        if rig.run(start, target, keep, n, dt) is not None:
            return None
        rig.forget_contacts(dt)
        return rig.first

    def free_path(self, start: Point, target: Point) -> tuple[Point, ...]:
        """The recorded path of a contact-free move from ``start`` to ``target``."""
        return _free_path(start, target, self.scene.physics.substep)

    def move(
        self,
        start: Point,
        target: Point,
        engaged: bool,
        hang: float | None,
        object_xy: tuple[float, float] | None,
        bin_xy: XY | None = None,
        resolve: bool = True,
    ) -> MoveResult | None:
        """Move the gripper from ``start`` to ``target``.

        ``hang`` is how far below the tip a held object's base hangs (``None`` when
        nothing is held); ``object_xy`` is where the standing object is; ``bin_xy``
        where the bin stands (the layout's; by default the configured centre).
        ``resolve=False`` returns ``None`` at a contact instead of resolving it.
        """
        holding = hang is not None
        bin_xy = (self.scene.bin.x, self.scene.bin.y) if bin_xy is None else bin_xy
        length = math.dist(start, target)
        n = max(1, math.ceil(length / self.scene.physics.substep - 1e-9))
        dt = self.scene.physics.substep / self.scene.physics.speed
        keep = thinned(n)
        surround = _surrounds(start, target, engaged, object_xy, self.scene.gripper.capture)
        # fingers that came down around an off-centre object (within capture) and leave
        # it other than straight up or down touch it from the start, though a move
        # straight away from it may clear it within the first substep
        inside = not surround and _starts_in_object(self.scene, start, object_xy)

        def free() -> MoveResult:
            return MoveResult(self.free_path(start, target), False, False, object_xy, (bin_xy[0], bin_xy[1], 0.0))

        def stepped() -> float | None:
            """The stepped detection's first contact (``None``: contact-free)."""
            first = self._stepped_first(start, target, holding, hang, surround, object_xy, bin_xy, keep, n, dt)
            return 0.0 if first is None and inside else first

        detected: float | None = None
        known = self.detect == "stepped"  # whether ``detected`` is the stepped detection's
        if known:
            bound = detected = stepped()
        else:
            # The swept queries find every contact the stepped detection would
            # (and, rarely, a graze of under MISSABLE_DEPTH that it steps over):
            # no contact, no physics. A contact is confirmed below by the
            # resolving runs, or by the stepped detection where they cannot tell.
            bound = self._swept(start, target, hang, object_xy, bin_xy, surround)
            if bound is None and inside:
                bound = 0.0
            if bound is not None and not resolve:
                bound = detected = stepped()
                known = True
        if bound is None:
            return free()
        if not resolve:
            return None
        # Resolve the contact in a fresh space: first in equal substeps (the stepping
        # the default scene's outcomes were made with), and again split at every
        # height crossing if that run saw its first contact more than a substep
        # after the stepped detection did (a contact equal substeps step over). The
        # swept bound is at or before that detection, so a first contact within a
        # substep of the bound needs no stepped detection; a later one asks it.
        # The split run steps exactly as the stepped detection does: when it sees
        # no contact, neither does that detection, and the move is contact-free.
        self.full_runs += 1
        for split in (False, True):
            full = Rig(self.scene, holding, resolve=True, bin_xy=bin_xy, plan=self._bodies)
            full.place(start, object_xy)
            full.hang, full.surround = hang or 0.0, surround
            path = full.run(start, target, keep, n, dt, split=split)
            assert path is not None
            if split or full.first is None:
                continue
            if not known and full.first <= bound + 1 / n + 1e-12:
                break
            if not known:
                detected, known = stepped(), True
            if detected is not None and full.first <= detected + 1 / n + 1e-12:
                break
        if full.first is None:
            if inside:  # the stepping cleared the object before its first contact: knocked where it stood
                return MoveResult(tuple(path), True, False, object_xy, (bin_xy[0], bin_xy[1], 0.0))
            return free()
        full.settle(dt)
        obj = full.floor_xy
        if full.object is not None:
            obj = full.object_xy()
        return MoveResult(tuple(path), full.knocked, full.bin_hit, obj, full.bin_pose())


@functools.lru_cache(maxsize=2**16)
def _free_path(start: Point, target: Point, substep: float) -> tuple[Point, ...]:
    """A contact-free move's path: the same few lattice moves recur all run, so each is computed once."""
    n = max(1, math.ceil(math.dist(start, target) / substep - 1e-9))
    return tuple(straight_path(start, target, thinned(n), n))


def _surrounds(start: Point, target: Point, engaged: bool, object_xy: tuple[float, float] | None, capture: float = 0.0) -> bool:
    """An open gripper moving vertically at the object's xy surrounds it (within
    ``capture`` of it: the fingers' opening, ``scene.gripper.capture``)."""
    if engaged or object_xy is None or abs(start[0] - target[0]) >= H_EPS or abs(start[1] - target[1]) >= H_EPS:
        return False
    if capture:
        return math.hypot(start[0] - object_xy[0], start[1] - object_xy[1]) <= capture + H_EPS
    return abs(start[0] - object_xy[0]) < H_EPS and abs(start[1] - object_xy[1]) < H_EPS


def _starts_in_object(scene: SceneConfig, start: Point, object_xy: XY | None) -> bool:
    """Whether the fingers at ``start`` already overlap the standing object (in the
    plane and in height): only after coming down around it within ``capture``."""
    if object_xy is None or not H_EPS - scene.gripper.height < start[2] < scene.object.height - H_EPS:
        return False
    return math.hypot(start[0] - object_xy[0], start[1] - object_xy[1]) < scene.gripper.radius + scene.object.radius - H_EPS
