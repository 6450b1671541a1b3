"""The task's transition function: (state, action) -> next state, reward, rule.

This is the whole MDP, deterministic and Markov: the outcome depends only on the
state and the action. :class:`SceneModel` optionally memoises transitions in an
exact cache keyed on the full physical state (:class:`~uarm_tui.sim.state.ArmState`).

Each :class:`~uarm_tui.sim.transition.Transition` also carries its encoded next
state and the environment's ``info`` for it (``sim/transition.py``).
"""

from __future__ import annotations

import math
import threading
from functools import cached_property

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.interface import BinPose, Place, StateInfo, StepInfo
from uarm_tui.sim.lattice import Lattice, Point
from uarm_tui.sim.layouts import XY, Layout, LayoutSet, drop_points, enumerate_layouts, fits_in_opening, touches_bin
from uarm_tui.sim.model_sharing import TransitionSharing
from uarm_tui.sim.physics import MoveResult, World
from uarm_tui.sim.relative import relative_lower_bound
from uarm_tui.sim.rules import Facts, Rule, decide
from uarm_tui.sim.state import ArmState, StateCodec
from uarm_tui.sim.transition import Prediction, Transition, step_info
from uarm_tui.sim.uniform import grasp_points

__all__ = ["SceneModel", "Transition", "Prediction", "step_info"]


# transitions a model keeps as objects (about 370 bytes each, sharing their next state and its
# description: the wide scene meets 280,000, so it never reaches this; a deep dqn run met 355,000 in
# 6,000 episodes); past it the oldest half live on as records of about 70 bytes
# (sim/shared_transitions.py), rebuilt in microseconds when met again
CACHE_LIMIT = 400_000


class SceneModel(TransitionSharing):
    """Simulates one scene. ``cache=True`` memoises every transition exactly.

    ``layouts`` are the scene's start layouts and the bin positions they use
    (``bins``, indexed by ``ArmState.bin``). A fixed scene has one, the
    configured one, which is the default; a random scene's model is handed
    them (``sim.witness.start_layouts``: only those whose episode can succeed,
    which ``sim.factory.scene_model`` and ``PickPlaceEnv`` do)."""

    def __init__(self, scene: SceneConfig | None = None, cache: bool = True, layouts: LayoutSet | None = None,
                 cache_limit: int = CACHE_LIMIT, base: SceneModel | None = None) -> None:
        self.scene = scene or SceneConfig()
        if layouts is None:
            if self.scene.layout.random:
                raise ValueError("a random scene's model needs its layouts: use sim.factory.scene_model(scene)")
            layouts = enumerate_layouts(self.scene)
        self.lattice = Lattice(self.scene) if base is None else base.lattice
        self.bins: tuple[XY, ...] = layouts.bins
        self.layouts: tuple[Layout, ...] = layouts.layouts
        # a uniform object stands off the lattice until its first grasp: where, by bin slot (each
        # continuous layout has its own); afterwards, as on the lattice, wherever it was released
        self.start_objects: dict[int, XY] | None = (
            {lay.bin_slot: lay.object for lay in self.layouts} if self.scene.layout.object == "uniform" else None
        )
        self.codec = StateCodec(self.lattice, len(self.bins))
        self.world = World(self.scene) if base is None else base.world
        # a model shared between threads (the dashboard's race lanes and its Q* worker)
        # simulates one move at a time: Chipmunk calls release the GIL
        self._world_lock = threading.Lock() if base is None else base._world_lock
        self.cache_enabled = cache
        self._cache: dict[tuple[ArmState, int], Transition] = {}
        self._states: dict[int, tuple[ArmState, StateInfo, int, Point | None]] = {}  # see interned
        self._rest_poses: dict[int, BinPose] = {}  # see rest_pose
        self.cache_limit = cache_limit  # transitions kept as objects; the rest as compact records (model_sharing.py)
        self._failures: set[tuple[ArmState, int]] = set()  # plan_step's unresolved contacts
        self._drops: dict[int, tuple[tuple[int, int], ...]] = {}
        self._fresh: list[tuple[tuple[ArmState, int], Transition]] | None = None  # see note_fresh
        self._known: dict[tuple[ArmState, int], tuple] = {}  # add_known's entries, not yet needed here
        self.simulated = 0
        self.n_actions = self.lattice.n_actions

    def sibling(self, layouts: LayoutSet, cache: bool = True) -> SceneModel:
        """A model of the same scene with other start layouts (a uniform scene's drawn
        ones), sharing this one's lattice and physics: cheap to build per episode."""
        return SceneModel(self.scene, cache=cache, layouts=layouts, cache_limit=self.cache_limit, base=self)

    def start_state_of(self, layout: int) -> ArmState:
        """The start of an episode in ``layouts[layout]``: the gripper at the scene's
        start, open; the object standing where the layout puts it."""
        lay = self.layouts[layout]
        return ArmState(
            self.lattice.cell_of_point(self.scene.start),
            False,
            Place.STANDING,
            self.lattice.xy_of_point(*lay.object),
            False,
            lay.bin_slot,
        )

    @cached_property
    def start_state(self) -> ArmState:
        """The start of layout 0 (the only one in a fixed scene)."""
        return self.start_state_of(0)

    def start_info_of(self, layout: int) -> StepInfo:
        """The ``info`` that ``reset`` returns in ``layouts[layout]`` (without ``layout``)."""
        return self.reset_info(self.start_state_of(layout))

    def reset_info(self, s: ArmState) -> StepInfo:
        """The ``info`` of a reset into the start state ``s`` (without ``layout``)."""
        return step_info(self.codec, s, None, (), self.object_position(s), self.bin_pose(s))

    @cached_property
    def start_info(self) -> StepInfo:
        """The ``info`` that ``reset`` returns in layout 0 (read-only; copy it)."""
        return self.start_info_of(0)

    @property
    def cache_size(self) -> int:
        return len(self._cache)

    # --- geometry of a state -------------------------------------------------------
    def bin_xy(self, s: ArmState) -> XY:
        return self.bins[s.bin]

    def bin_pose(self, s: ArmState) -> BinPose:
        """Where the bin stands, untouched (x, y, angle)."""
        x, y = self.bins[s.bin]
        return (x, y, 0.0)

    def drop_xy(self, slot: int) -> tuple[tuple[int, int], ...]:
        """The lattice xy indices from which a released object lands in bin ``slot``."""
        hit = self._drops.get(slot)
        if hit is None:
            lat = self.lattice
            points = drop_points(self.scene, self.bins[slot])
            hit = self._drops[slot] = tuple((lat.index_of(x, 0), lat.index_of(y, 1)) for x, y in points)
        return hit

    def hang(self, s: ArmState) -> float:
        """How far below the tip a held object's base hangs."""
        return s.slot * self.scene.step

    def object_position(self, s: ArmState) -> Point | None:
        """Where the object's base centre is in a non-terminal state."""
        if s.place == Place.STANDING:
            x, y = self.standing_xy(s)
            return (x, y, 0.0)
        if s.place == Place.HELD:
            x, y, z = self.lattice.cell_point(s.gripper)
            return (x, y, round(z - self.hang(s), 10))
        return None

    def standing_xy(self, s: ArmState) -> XY:
        """Where a standing object's centre is: its lattice xy, or (a uniform object
        not yet grasped) where its layout put it."""
        if self.start_objects is not None and not s.grasped:
            return self.start_objects[s.bin]
        return self.lattice.xy_point(s.slot)

    def over_object(self, s: ArmState) -> bool:
        """Is the gripper's xy one from which the open fingers, coming straight down,
        close around the standing object (its own xy, or within ``gripper.capture``)?"""
        x, y, _ = self.lattice.cell_point(s.gripper)
        ox, oy = self.standing_xy(s)
        capture = self.scene.gripper.capture
        if capture:
            return math.hypot(x - ox, y - oy) <= capture + 1e-9
        return abs(x - ox) < 1e-9 and abs(y - oy) < 1e-9

    def grasp_xy(self, s: ArmState) -> tuple[tuple[int, int], ...]:
        """The lattice xy indices over which the standing object can be grasped: its
        own, and every other within ``capture`` (``over_object``'s rule; on the
        lattice that reaches a neighbour only when ``capture >= step``)."""
        own = self.lattice.xy_indices(s.slot)
        if self.scene.gripper.capture == 0.0:
            return (own,)
        lat = self.lattice
        near = tuple((lat.index_of(x, 0), lat.index_of(y, 1)) for x, y in grasp_points(self.scene, self.standing_xy(s)))
        if self.start_objects is None or s.grasped:  # on the lattice: its own xy first, as without a capture
            return (own, *(p for p in near if p != own))
        return near

    def can_grasp(self, s: ArmState) -> bool:
        """Open gripper around a standing object, tip between its base and its top."""
        if s.engaged or s.place != Place.STANDING:
            return False
        z = self.lattice.cell_point(s.gripper)[2]
        return self.over_object(s) and 1e-9 < z < self.scene.object.height - 1e-9

    def lower_bound(self, s: ArmState) -> int:
        """A number of actions no successful continuation from ``s`` can beat.

        Success needs a release over the opening while holding; holding needs an
        engage at the grasp pose with an open gripper; a standing object is never
        over the opening. The grasp pose can only be entered straight down (any
        other approach brings the fingers onto the object just before it), so from
        another xy it takes two moves. Planners (the exact solver) use this as an
        admissible A* heuristic; the tests check it against exhaustive search."""
        if s.terminal:
            return 0 if s.place == Place.IN_BIN else self.scene.max_actions + 1
        if self.lattice.relative:
            return relative_lower_bound(self, s)
        x, y, z = self.lattice.cell_point(s.gripper)
        if s.holding:
            return 1 if fits_in_opening(self.scene, x, y, self.bins[s.bin]) else 2
        if self.can_grasp(s._replace(engaged=False)):
            moves = 0
        else:
            moves = 1 if self.over_object(s) else 2
        return moves + (1 if s.engaged else 0) + 3  # engage, move over the opening, release

    # --- the transition function ---------------------------------------------------
    def step(self, s: ArmState, action: int) -> Transition:
        if self.cache_enabled:
            hit = self._cache.get((s, action))
            if hit is not None:  # only valid (state, action) pairs are ever stored
                return hit
            if self._known:
                hit = self._take_known((s, action))
                if hit is not None:
                    return hit
        self._check(s, action)
        if self._records is not None:
            hit = self._take_record(s, action)
            if hit is not None:
                return hit
        t = self._simulate(s, action)
        if self.cache_enabled:
            self._remember((s, action), t)
            if self._fresh is not None:
                self._fresh.append(((s, action), t))
        if self._records is not None:
            self._give_record(s, action, t)
        return t

    def plan_step(self, s: ArmState, action: int) -> Transition | None:
        """``step``, except that an action ending in a contact (always a failure)
        gives ``None`` without resolving the contact: what a planner needs to know,
        several times faster. Never changes what ``step`` returns."""
        hit = self._cache.get((s, action))
        if hit is not None:
            return hit
        if (s, action) in self._failures:
            return None
        if self._known:
            hit = self._take_known((s, action))
            if hit is not None:
                return hit
        self._check(s, action)
        if not self.lattice.is_move(action) or self.lattice.blocked(s.gripper, action):
            return self.step(s, action)
        self.simulated += 1
        res = self._world_move(s, action, resolve=False)
        if res is None:
            self._failures.add((s, action))
            return None
        t = self._moved(s, action, res)
        if self.cache_enabled:
            self._remember((s, action), t)
            if self._fresh is not None:
                self._fresh.append(((s, action), t))
        return t

    def predict(self, s: ArmState, action: int) -> Transition | Prediction:
        """What ``action`` does if it makes no contact, without running physics: a
        planner's cheap guess, exact whenever the action does not end in a contact
        (which is always a failure). Engage and disengage involve no physics, so
        their prediction is their transition."""
        hit = self._cache.get((s, action))
        if hit is not None:
            return hit
        self._check(s, action)
        if not self.lattice.is_move(action):
            return self.step(s, action)
        nxt = s._replace(gripper=self.lattice.move_target(s.gripper, action))
        return Prediction(self._move_reward[s.engaged and not s.holding], self.codec.encode(nxt))

    def predict_all(self, s: ArmState) -> list[Transition | Prediction]:
        """``predict`` for every action, in action order (the moves by arithmetic on
        the encoding: only the gripper's cell changes)."""
        self._check(s, 0)
        codec = self.codec
        base = codec.encode(s._replace(gripper=0))
        stride = 2 * codec.n_object_codes  # one gripper cell in the encoding
        reward = self._move_reward[s.engaged and not s.holding]
        cache, key = self._cache, s
        out: list[Transition | Prediction] = []
        for a, cell in enumerate(self.lattice.move_targets(s.gripper)):
            hit = cache.get((key, a))
            out.append(hit if hit is not None else Prediction(reward, base + cell * stride))
        out.append(self.step(s, self.lattice.engage))
        out.append(self.step(s, self.lattice.disengage))
        return out

    @cached_property
    def _move_reward(self) -> dict[bool, float]:
        """A contact-free move's reward, by whether it ends engaged and empty."""
        return {empty: decide(Facts(engaged_empty=empty)).reward for empty in (False, True)}

    def _check(self, s: ArmState, action: int) -> None:
        if s.terminal:
            raise ValueError("the episode has ended; reset before stepping again")
        if not 0 <= action < self.n_actions:
            raise ValueError(f"action {action} is outside [0, {self.n_actions})")

    def _simulate(self, s: ArmState, action: int) -> Transition:
        self.simulated += 1
        lat = self.lattice
        bin_pose = self.bin_pose(s)
        if lat.is_move(action) and lat.blocked(s.gripper, action):  # stays: no physics
            return self._finish(s, decide(Facts(engaged_empty=s.engaged and not s.holding)), (), bin_pose)
        if lat.is_move(action):
            res = self._world_move(s, action, resolve=True)
            assert res is not None
            return self._moved(s, action, res)
        if action == lat.engage:
            if self.can_grasp(s):
                z_level = lat.cell_indices(s.gripper)[2]
                nxt = ArmState(s.gripper, True, Place.HELD, z_level, True, s.bin)
                rule = decide(Facts(first_grasp=not s.grasped))
            else:
                nxt = s._replace(engaged=True)
                rule = decide(Facts(engaged_empty=not s.holding))
            return self._finish(nxt, rule, (), bin_pose)
        # disengage
        if not s.holding:
            return self._finish(s._replace(engaged=False), decide(Facts()), (), bin_pose)
        x, y, _ = lat.cell_point(s.gripper)
        at = self.bins[s.bin]
        if fits_in_opening(self.scene, x, y, at):
            rule = decide(Facts(released_in_bin=True))
        elif touches_bin(self.scene, x, y, at):
            rule = decide(Facts(toppled=True))
        else:
            rule = decide(Facts(released_outside_bin=True))
        nxt = ArmState(s.gripper, False, Place.STANDING, lat.xy_of_point(x, y), True, s.bin)
        return self._finish(nxt, rule, (), bin_pose, dropped=(x, y, 0.0))

    def _world_move(self, s: ArmState, action: int, resolve: bool) -> MoveResult | None:
        lat = self.lattice
        standing = self.object_position(s) if s.place == Place.STANDING else None
        with self._world_lock:  # the world's reused spaces and buffers serve one move at a time
            return self.world.move(
                lat.cell_point(s.gripper),
                lat.cell_point(lat.move_target(s.gripper, action)),
                s.engaged,
                self.hang(s) if s.holding else None,
                None if standing is None else standing[:2],
                self.bins[s.bin],
                resolve=resolve,
            )

    def _moved(self, s: ArmState, action: int, res: MoveResult) -> Transition:
        lat = self.lattice
        outside = False
        if res.object_xy is not None:
            (x0, x1), (y0, y1), _ = self.scene.ranges()
            ox, oy = res.object_xy
            outside = not (x0 <= ox <= x1 and y0 <= oy <= y1)
        facts = Facts(
            outside=outside,
            toppled=res.knocked,
            bin_displaced=res.bin_hit,
            engaged_empty=s.engaged and not s.holding,
        )
        nxt = s._replace(gripper=lat.move_target(s.gripper, action))
        dropped = None if res.object_xy is None else (res.object_xy[0], res.object_xy[1], 0.0)
        return self._finish(nxt, decide(facts), res.path, res.bin_pose, dropped=dropped)

    def _finish(
        self,
        nxt: ArmState,
        rule: Rule,
        path: tuple[Point, ...],
        bin_pose: BinPose,
        dropped: Point | None = None,
    ) -> Transition:
        place = rule.place
        if place is not None:
            obj = dropped if dropped is not None else self.object_position(nxt)
            nxt = ArmState(nxt.gripper, nxt.engaged and place != Place.IN_BIN, place, 0, False, nxt.bin)
        nxt, described, code, at = self.interned(nxt, self.codec.encode(nxt))
        if place is None:
            obj = at
        return Transition(nxt, rule.reward, rule, path, obj, self.rest_pose(bin_pose, nxt.bin), code, described)

    def interned(self, s: ArmState, code: int) -> tuple[ArmState, StateInfo, int, Point | None]:
        """One shared copy, for every transition into the state ``s`` (of code ``code``),
        of the state, its description, its code and (not terminal) the object's position:
        a cached transition then takes about a third of the bytes (the copies are bounded
        by the states met, as the environment's memos are)."""
        kept = self._states.get(code)
        if kept is None or kept[0] != s:
            kept = self._states[code] = (s, self.codec.describe(s), code, None if s.terminal else self.object_position(s))
        return kept

    def rest_pose(self, pose: BinPose, slot: int) -> BinPose:
        """``pose``, as the one shared tuple of bin ``slot``'s untouched pose when it is that."""
        rest = self._rest_poses.get(slot)
        if rest is None:
            rest = self._rest_poses[slot] = self.bin_pose(ArmState(0, False, Place.STANDING, 0, False, slot))
        return rest if pose == rest else pose
