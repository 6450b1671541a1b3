"""The environment's contract with its users: the words and shapes that cross the seam.

``learn``, ``replay`` and ``ui`` may import this module (and ``sim.config``) but
nothing else of the simulator, so everything they need to read a step lives
here, typed: where the object is (:class:`Place`), how an episode ended
(:class:`Outcome`), what ``info`` holds (:class:`StepInfo`), and what a learner
or a planner needs from an environment (:class:`LearningEnv`, :class:`PlanningEnv`).
It imports nothing heavy, so it is cheap to import anywhere.
"""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING, Any, Protocol, TypedDict

if TYPE_CHECKING:  # types only: importing them would load the simulator
    from uarm_tui.sim.config import SceneConfig

Point = tuple[float, float, float]
BinPose = tuple[float, float, float]  # x, y (m) and angle (rad)


class Place(str, enum.Enum):
    """Where the object is. A ``str`` enum: it compares equal to, and is written
    to files as, its plain value (``"held"``), so replays and CSVs stay readable."""

    STANDING = "standing"
    HELD = "held"
    IN_BIN = "in_bin"
    TOPPLED = "toppled"
    OUTSIDE = "outside"
    BIN_DISPLACED = "bin_displaced"

    def __str__(self) -> str:  # "held", not "Place.HELD", in messages and f-strings
        return self.value

    # equal to its plain value, so it must hash like it too (Enum hashes the name):
    # a state holding Place.HELD and one holding "held" are the same dict key
    __hash__ = str.__hash__

    @property
    def terminal(self) -> bool:
        return self in TERMINAL_PLACES


TERMINAL_PLACES = (Place.IN_BIN, Place.TOPPLED, Place.OUTSIDE, Place.BIN_DISPLACED)


class Outcome(str, enum.Enum):
    """How an episode ended, in one word (the same word everywhere it is shown)."""

    SUCCESS = "success"
    TRUNCATED = "truncated"
    FAILURE = "failure"

    def __str__(self) -> str:
        return self.value

    @classmethod
    def of(cls, success: bool, truncated: bool) -> "Outcome":
        if success:
            return cls.SUCCESS
        return cls.TRUNCATED if truncated else cls.FAILURE


class StateInfo(TypedDict, total=False):
    """``info["state"]``: the decoded state as plain data."""

    gripper: Point
    gripper_cell: tuple[int, int, int]
    engaged: bool
    object: Place
    grasped_before: bool
    object_xy: tuple[float, float]  # only while standing
    grasp_level: int  # only while held
    bin_slot: int  # only with a random bin: which of the scene's bin positions


class LayoutInfo(TypedDict):
    """``info["layout"]``: the episode's start layout (see ``PickPlaceEnv.layouts``)."""

    index: int
    object: tuple[float, float]  # the object's start centre, m
    bin: tuple[float, float]  # the bin's centre, m


class StepInfo(TypedDict):
    """The ``info`` of ``reset`` and ``step``. Values are immutable (tuples), except
    ``state`` and ``layout``, which are the caller's own small dicts."""

    state: StateInfo
    gripper: Point
    object: Point | None
    bin: BinPose
    rule: int  # 0 after a reset
    rule_name: str  # "reset" after a reset
    path: tuple[Point, ...]
    is_success: bool
    layout: LayoutInfo


class DiscreteSpace(Protocol):
    n: Any  # gymnasium's Discrete.n (a numpy integer)


class TransitionResult(Protocol):
    """What ``transition`` returns (``sim.model.Transition``)."""

    reward: float
    obs: int

    @property
    def terminated(self) -> bool: ...

    @property
    def success(self) -> bool: ...


class RuleLike(Protocol):
    number: int
    name: str
    reward: float
    ends: bool
    success: bool


class LearningEnv(Protocol):
    """What training needs from an environment: the Gymnasium calls and labels."""

    observation_space: DiscreteSpace
    action_space: DiscreteSpace
    start_obs: int
    layouts: tuple[LayoutInfo, ...]  # one for a fixed scene

    @property
    def scene(self) -> "SceneConfig": ...

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[int, StepInfo]: ...

    def step(self, action: int) -> tuple[int, float, bool, bool, StepInfo]: ...

    def action_label(self, action: int) -> str: ...

    # start layouts: reset(options={"layout": k}) starts in layouts[k]; one layout
    # unless [scene.layout] is random
    @property
    def layouts(self) -> tuple[LayoutInfo, ...]: ...


class PlanningEnv(LearningEnv, Protocol):
    """Also the exact model, for the solver and for measurement (never for learners
    that claim to be model-free or to learn their own model)."""

    reward_table: tuple[RuleLike, ...]

    def transition(self, obs: int, action: int) -> TransitionResult: ...

    def lower_bound(self, obs: int) -> int: ...

    def layout_start_obs(self, layout: int) -> int: ...

    def encode(self, state: Any) -> int: ...

    def decode(self, obs: int) -> Any: ...

    # the planning interface speaks in state codes (``start_obs``, ``transition``);
    # an agent's table is indexed by what it observes in them (the code itself
    # unless [scene] observation = "egocentric")
    def observe(self, code: int) -> int: ...


def make_env(scene: "SceneConfig | None" = None) -> PlanningEnv:
    """A fresh environment for ``scene``: the factory for callers that may not
    import the simulator's modules themselves (``learn``). Loads Pymunk."""
    from uarm_tui.sim.env import PickPlaceEnv

    return PickPlaceEnv(scene)


def space_sizes(scene: "SceneConfig") -> tuple[int, int]:
    """``(observations, actions)`` of ``scene``, from its lattice and state codec
    alone: no physics is built (table files are checked against these)."""
    codec = state_codec(scene)
    if scene.egocentric:
        from uarm_tui.sim.egocentric import EgocentricView
        from uarm_tui.sim.layouts import enumerate_layouts

        return EgocentricView(codec.lattice, enumerate_layouts(scene).bins).n, codec.lattice.n_actions
    return codec.n, codec.lattice.n_actions


def state_codec(scene: "SceneConfig") -> Any:
    """The scene's ``StateCodec`` (as the model builds it: one bin slot per bin
    position its layouts use), from pure geometry."""
    from uarm_tui.sim.lattice import Lattice
    from uarm_tui.sim.layouts import enumerate_layouts
    from uarm_tui.sim.state import StateCodec

    return StateCodec(Lattice(scene), len(enumerate_layouts(scene).bins))
