"""``PickPlaceEnv``: the pick-and-place task as a Gymnasium environment."""

from __future__ import annotations

import operator
from functools import cached_property
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.egocentric import EgocentricView
from uarm_tui.sim.features import N_FEATURES, FeatureView
from uarm_tui.sim.interface import LayoutInfo, StepInfo, TransitionResult
from uarm_tui.sim.layouts import held_out_split
from uarm_tui.sim.model import SceneModel, Transition
from uarm_tui.sim.render import SceneSnapshot, draw
from uarm_tui.sim.rules import RULES
from uarm_tui.sim.state import ArmState
from uarm_tui.sim.uniform import start_heights, uniform_bin_box
from uarm_tui.sim.uniform_episode import DrawnEpisode
from uarm_tui.sim.witness import start_layouts


BIN_VIEWS = 4096  # a uniform scene's egocentric views kept, one per bin centre met (a few episodes' worth)


class PickPlaceEnv(gym.Env):
    """A uArm with a gripper picks up a cylinder and drops it into a bin.

    ## Description
    The seed report's task on a Pymunk "2D plus height" world: the gripper moves
    between lattice points of the active space in straight, physically simulated
    moves; it must grasp the object from directly above, lift it over the bin's
    rim and release it into the bin.

    ## Action Space
    ``Discrete(62)`` for the default scene: actions ``0..59`` move to the interior
    lattice points (ordered by height, then y, then x; see ``action_label``),
    ``60`` engages the gripper and ``61`` disengages it.

    ## Observation Space
    ``Discrete(n)``: one integer encoding the gripper cell, the grip state, the
    object's place (standing at a lattice xy, held at a grasp level, or a terminal
    outcome) and whether the object was already grasped this episode. Use
    ``decode``/``encode`` to convert. Every non-terminal physical state is exactly
    described by its observation (the environment is Markov).

    With ``[scene] observation = "egocentric"``, ``Discrete(n)`` of the offsets
    from the gripper (``sim/egocentric.py``). With ``observation = "features"``,
    ``Box(-1, 1, (23,), float32)``: the gripper's lattice position and grip, a
    one-hot of the object's place, the grasp flag and level, the object's and the
    bin's positions, and the offsets gripper-to-object, gripper-to-bin and
    object-to-bin, each scaled to [-1, 1] (the layout is
    ``uarm_tui.sim.features.FEATURE_NAMES``). It is a function of the full state,
    so this view is Markov too.

    ## Rewards
    The report's table in priority order: -10 object outside the active space,
    -10 toppled, -10 bin displaced, -3 engaged and empty, -3 released outside the
    bin, +5 first grasp, +10 released into the bin, -1 otherwise.

    ## Episode End
    Terminated on rules 1, 2, 3 (failure) or 7 (success); truncated after
    ``scene.max_actions`` actions (100 by default).

    ## Information
    ``info`` holds ``state`` (the decoded state), ``gripper``, ``object``, ``bin``
    (positions in metres), ``rule`` and ``rule_name`` (what decided the reward),
    ``path`` (the gripper's thinned path during a move), ``is_success`` and
    ``layout`` (the episode's start layout: ``index``, ``object``, ``bin``).

    ## Layouts
    With ``[scene.layout]`` random, each ``reset`` draws a start layout uniformly
    from ``layouts`` with ``self.np_random``; ``reset(options={"layout": k})``
    picks layout ``k``. With the default fixed layout there is one, and ``reset``
    draws nothing. With ``"uniform"`` layouts ``layouts`` is the check sample
    (``scene.layout.checks`` layouts drawn with ``split_seed``, each with state
    codes of its own); ``reset()`` draws a new continuous layout every episode
    (``info["layout"]["index"]`` is -1), ``reset(options={"object": (x, y),
    "bin": (x, y)})`` plays that one (checked: ``sim.uniform.valid_layout``), and
    ``options["object_seen"]`` tells the observation another object position than
    the physics uses (position noise).

    ## Arguments
    ``scene``: a :class:`SceneConfig` (default: the report's scene);
    ``render_mode``: ``None`` or ``"ansi"``; ``cache``: memoise transitions exactly
    (identical results, faster), or pass a shared :class:`SceneModel` as ``model``.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        scene: SceneConfig | None = None,
        render_mode: str | None = None,
        cache: bool = True,
        model: SceneModel | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        if model is None:
            scene = scene or SceneConfig()
            model = SceneModel(scene, cache=cache, layouts=start_layouts(scene))
        self.model = model
        self.scene = self.model.scene
        self.lattice = self.model.lattice
        self.codec = self.model.codec
        self.render_mode = render_mode
        self.view = EgocentricView(self.lattice, self.model.bins) if self.scene.egocentric else None
        self.features = FeatureView(self.lattice, self.model.bins, self.model.start_objects) if self.scene.features else None
        if self.features is not None:
            self.observation_space: spaces.Space = spaces.Box(-1.0, 1.0, (N_FEATURES,), dtype=np.float32)
        else:
            self.observation_space = spaces.Discrete(self.codec.n if self.view is None else self.view.n)
        self.action_space = spaces.Discrete(self.lattice.n_actions)
        self.state: ArmState = self.model.start_state
        self.steps = 0
        self.last: Transition | None = None
        self.start_obs = self.codec.encode(self.model.start_state)  # layout 0's
        self._max_actions = self.scene.max_actions
        self.layouts: tuple[LayoutInfo, ...] = tuple(lay.info() for lay in self.model.layouts)
        self.layout = 0
        self.training_layouts, self.held_out_layouts = held_out_split(self.scene.layout, len(self.layouts))
        self._starts: dict[int, tuple[ArmState, int, StepInfo]] = {}
        self._several = len(self.training_layouts) > 1
        self._seen: dict[int, int] = {}
        self._memo: dict[int, ArmState] = {}
        self._codes: dict[bytes, int] = {}  # feature vector bytes -> state code (obs_index)
        self._bounds: dict[int, int] = {}
        # where the current episode plays: the model, or (a uniform scene's training episode) a drawn layout's
        self._drawn: DrawnEpisode | None = None
        self._bin_views: dict[tuple[float, float], EgocentricView] = {}  # a uniform scene's, by bin centre

    # --- encode / decode -----------------------------------------------------------
    def encode(self, state: ArmState) -> int:
        return self.codec.encode(state)

    def decode(self, obs: int) -> ArmState:
        """The state of ``obs`` (remembered: planners ask about the same ones often)."""
        s = self._memo.get(obs)
        if s is None:
            s = self._memo[obs] = self.codec.decode(obs)
        return s

    def observe(self, code: int) -> int:
        """What an agent observes in the state ``code``: the code itself with
        ``observation = "absolute"``; its egocentric view otherwise. The planning
        interface (``transition``, ``start_obs``, ``lower_bound``) speaks in state
        codes; ``reset`` and ``step`` return observations."""
        if self.view is None and self.features is None:
            return code
        obs = self._seen.get(code)
        if obs is None:
            if self.features is not None:
                obs = self.features.features(self.decode(code))
                obs.flags.writeable = False  # remembered and shared: nobody may change it
                self._codes[obs.tobytes()] = code
            else:
                obs = self.view.observe(self.decode(code))  # type: ignore[union-attr]
            self._seen[code] = obs
        return obs

    def obs_index(self, obs: Any) -> int:
        """The integer a record keeps for ``obs``: ``obs`` itself when it is one; for a
        feature vector (which is a one-to-one function of the state) its state code
        (in a drawn layout's episode: the code in that layout's own model)."""
        if self.features is None:
            return int(obs)
        key = np.asarray(obs, dtype=np.float32).tobytes()
        if self._drawn is not None and key in self._drawn.codes:
            return self._drawn.codes[key]
        return self._codes[key]

    @cached_property
    def _gripper_view(self) -> EgocentricView:
        """The egocentric view of this scene (its ``bin_sight``), whatever the observation."""
        if self.view is not None:
            return self.view
        return EgocentricView(self.lattice, self.model.bins, uniform_bin_box(self.scene))

    def seen_from_gripper(self, obs: Any, reach: int | None = None) -> tuple[int, ...]:
        """What the gripper sees in the state ``obs`` names: the digits of the egocentric
        view (``sim/egocentric.py``, the scene's ``bin_sight``), for any observation;
        with ``reach``, a standing object further than that many steps along an axis
        is seen at ``reach`` (its direction only: ``EgocentricView.within``)."""
        digits = self._seen_digits(obs)
        return digits if reach is None else self._gripper_view.within(digits, reach)

    def _seen_digits(self, obs: Any) -> tuple[int, ...]:
        if self.features is not None and self.scene.layout.uniform:
            return self._seen_in_uniform(np.asarray(obs, dtype=np.float32))
        if self.features is not None:
            state = self.features.state_of(np.asarray(obs, dtype=np.float32))
        elif self.view is not None:
            return self.view.split(int(obs))
        else:
            state = self.decode(int(obs))
        return self._gripper_view.digits(state)

    def _seen_in_uniform(self, x: np.ndarray) -> tuple[int, ...]:
        """``seen_from_gripper`` of a uniform scene's vector, from the vector alone (as
        for every feature vector: any process's, any layout's): the lattice state
        ``state_of`` names, seen with the bin where the vector puts it."""
        state = self.features.state_of(x)  # type: ignore[union-attr]
        bin_xy = self.features.positions(x)[1]  # type: ignore[union-attr]
        view = self._bin_views.get(bin_xy)
        if view is None:
            if len(self._bin_views) >= BIN_VIEWS:
                self._bin_views.clear()
            view = self._bin_views[bin_xy] = EgocentricView(self.lattice, (bin_xy,), uniform_bin_box(self.scene))
        return view.digits(state._replace(bin=0))

    def blocked_actions(self, obs: Any) -> np.ndarray:
        """The moves that cannot leave the gripper's cell in the state ``obs`` names
        (relative moves off the lattice or onto the floor: they cost a move and change
        nothing; none for lattice moves): ``(n_actions,)`` booleans, or ``(n, n_actions)``
        for a 2-D batch of feature vectors. Feature and plain state observations only."""
        table = self.lattice.blocked_table
        if self.features is not None:
            return table[self.features.gripper_cells(obs)]
        if self.view is not None:
            raise TypeError("blocked_actions reads feature vectors or state codes, not the egocentric view")
        return table[self.decode(int(obs)).gripper]

    def action_label(self, action: int) -> str:
        """E.g. ``move (-0.24, -0.08, 0.06)`` or ``engage`` (precomputed: replays ask per step)."""
        return self.lattice.labels[int(action)]

    # --- the Gymnasium API -----------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[int, StepInfo]:
        super().reset(seed=seed)  # seeds self.np_random
        self._drawn = None
        if self.scene.layout.uniform and not (options and "layout" in options):
            return self._reset_drawn(options)
        self.layout = k = self._choose_layout(options) if options or self._several else 0
        if options and "gripper" in options:
            start = self._start_at(k, options["gripper"])
        else:
            start = self._starts.get(k)
            if start is None:  # built once per layout: a reset is a lookup
                state = self.model.start_state_of(k)
                start = self._starts[k] = (state, self.observe(self.codec.encode(state)), self.model.start_info_of(k))
        self.state, obs, info = start
        self.steps = 0
        self.last = None
        return self._own(obs), self._copy_info(info)

    def _reset_drawn(self, options: dict[str, Any] | None) -> tuple[Any, StepInfo]:
        """A uniform scene's episode in a new layout: ``options["object"]`` and
        ``options["bin"]`` (m), or drawn with ``self.np_random``."""
        drawn = self._drawn = DrawnEpisode.start(self.model, self.np_random, options, self.gripper_start_cell)
        self.layout = -1
        self.state = drawn.state
        self.steps = 0
        self.last = None
        return self._own(drawn.observe(self.codec.encode(drawn.state))), self._copy_info(drawn.info)

    @property
    def episode_layout(self) -> LayoutInfo:
        """The current (or last) episode's start layout, as ``reset``'s ``info["layout"]``
        gave it (a uniform scene's drawn one: index -1), for drawings of it."""
        return (self.layouts[self.layout] if self._drawn is None else self._drawn.layout).copy()

    def _choose_layout(self, options: dict[str, Any] | None) -> int:
        n = len(self.layouts)
        if options and "layout" in options:
            k = options["layout"]
            if isinstance(k, bool) or not hasattr(k, "__index__") or not 0 <= operator.index(k) < n:
                raise ValueError(f"options['layout'] must be an integer in [0, {n - 1}], got {k!r}")
            return operator.index(k)
        pool = self.training_layouts
        return pool[int(self.np_random.integers(len(pool)))] if len(pool) > 1 else pool[0]

    @cached_property
    def start_positions(self) -> tuple[tuple[int, int, int], ...]:
        """Where ``reset(options={"gripper": (ix, iy, iz)})`` may start the gripper:
        every lattice xy at the scene's start height (interior xy only for lattice
        moves, which never reach the faces), when that height is above the object
        and the bin (so nothing touches at rest); else only the start."""
        lat, scene = self.lattice, self.scene
        iz = lat.index_of(scene.start[2], 2)
        if scene.start[2] < max(scene.object.height, scene.bin.height) - 1e-9:
            return (lat.cell_indices(self.model.start_state.gripper),)
        nx, ny, _ = lat.shape
        edge = 0 if lat.relative else 1
        # a continuous scene: every height above the object (a drawn episode lifts a start
        # beside its bin to the start height: DrawnEpisode.start), so the grasp is a few
        # actions from some starts; its layouts differ every episode, so nothing repeats
        heights = start_heights(scene) if scene.continuous else (iz,)
        return tuple((ix, iy, jz) for ix in range(edge, nx - edge) for iy in range(edge, ny - edge) for jz in heights)

    def gripper_start_cell(self, gripper: Any) -> int:
        """The cell of ``reset(options={"gripper": ...})``'s lattice point, checked."""
        where = tuple(gripper) if isinstance(gripper, (tuple, list)) else None
        if where not in self.start_positions:
            raise ValueError(f"options['gripper'] must be one of the start positions (env.start_positions), got {gripper!r}")
        return self.lattice.cell(*where)

    def _start_at(self, layout: int, gripper: Any) -> tuple[ArmState, int, StepInfo]:
        """Layout ``layout``'s start with the gripper at lattice point ``gripper``."""
        state = self.model.start_state_of(layout)._replace(gripper=self.gripper_start_cell(gripper))
        return state, self.observe(self.codec.encode(state)), self.model.reset_info(state)

    def layout_start_obs(self, layout: int) -> int:
        """The start observation of ``layouts[layout]``."""
        return self.codec.encode(self.model.start_state_of(layout))

    def step(self, action: int) -> tuple[int, float, bool, bool, StepInfo]:
        drawn = self._drawn
        t = (self.model if drawn is None else drawn.model).step(self.state, int(action))
        self.state = t.state
        self.steps += 1
        self.last = t
        ends = t.rule.ends
        truncated = not ends and self.steps >= self._max_actions
        obs = self.observe(t.obs) if drawn is None else drawn.observe(t.obs)
        return self._own(obs), t.reward, ends, truncated, self._hand_out(t.info)  # t.info is a new dict

    def _own(self, obs: Any) -> Any:
        """What ``reset`` and ``step`` hand out: a feature vector is the caller's own
        copy (``observe`` shares a remembered, read-only one); an integer is itself."""
        return obs.copy() if self.features is not None else obs

    def _copy_info(self, info: StepInfo) -> StepInfo:
        """A caller's own copy of a precomputed ``info`` (its values are immutable
        tuples; only the nested dicts need copying), with the episode's layout."""
        return self._hand_out(info.copy())

    def _hand_out(self, info: StepInfo) -> StepInfo:
        """``info``, a dict of the caller's own whose ``state`` is shared, made wholly
        the caller's (``state`` copied), with the episode's layout."""
        info["state"] = info["state"].copy()
        info["layout"] = self.episode_layout
        return info

    def transition(self, obs: int, action: int) -> Transition:
        """The model's outcome of ``action`` in ``obs``, without changing the episode.

        This is the environment's planning interface, used by the exact solver
        and open to model-based learners (Dyna-Q)."""
        return self.model.step(self.codec.decode(obs), int(action))

    # --- SharingEnv: what parallel actors hand each other ----------------------------
    def share_simulated(self) -> None:
        self.model.note_fresh()

    def take_simulated(self) -> list[Any]:
        return self.model.take_fresh()

    def add_simulated(self, entries: list[Any]) -> int:
        return self.model.add_known(entries)

    @property
    def simulated_count(self) -> int:
        return self.model.simulated

    def shared_table_bytes(self, writers: int) -> int:
        return self.model.shared_table_bytes(writers)

    def share_through(self, buffer: memoryview, writer: int, writers: int) -> Any:
        return self.model.share_through(buffer, writer, writers)

    def unshare(self) -> None:
        self.model.unshare()

    def plan_transition(self, obs: int, action: int) -> Transition | None:
        """``transition``, or ``None`` when the action ends in a contact (always a
        failure), without resolving it: faster for planners that only need to know
        that. ``transition`` still gives the exact outcome afterwards."""
        return self.model.plan_step(self.decode(obs), int(action))

    def predict_transition(self, obs: int, action: int) -> TransitionResult:
        """The outcome of ``action`` in ``obs`` if it makes no contact, without
        physics (exact unless it makes one, which always ends in failure): lets
        a planner queue actions and simulate only those it needs."""
        return self.model.predict(self.decode(obs), int(action))

    def predict_transitions(self, obs: int) -> Sequence[TransitionResult]:
        """``predict_transition`` for every action, in action order (faster)."""
        return self.model.predict_all(self.decode(obs))

    def lower_bound(self, obs: int) -> int:
        """At least this many more actions are needed to succeed from ``obs``."""
        h = self._bounds.get(obs)
        if h is None:
            h = self._bounds[obs] = self.model.lower_bound(self.decode(obs))
        return h

    reward_table = RULES

    def snapshot(self) -> SceneSnapshot:
        """Positions of everything now, for drawings."""
        t = self.last
        s = self.state
        model = self.model if self._drawn is None else self._drawn.model
        obj = t.object if t is not None else model.object_position(s)
        bin_pose = t.bin if t is not None else model.bin_pose(s)
        return SceneSnapshot(self.lattice.cell_point(s.gripper), s.engaged, s.holding, obj, s.place, bin_pose)

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        return "\n".join(draw(self.scene, self.snapshot())) + "\n"
