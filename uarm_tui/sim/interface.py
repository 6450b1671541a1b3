"""The simulator's contract with its users: the words and shapes that cross the seam.

Why it is built so: docs/architecture.md, "Module notes", ``sim/interface.py``."""

from __future__ import annotations

import dataclasses
import enum
from typing import Any, Protocol, Sequence, TypedDict, runtime_checkable

Point = tuple[float, float, float]
XY = tuple[float, float]
BinPose = tuple[float, float, float]  # x, y (m) and angle (rad)

MAX_PATH_POINTS = 30  # a move's recorded path is thinned to at most this many points

# the relative moves (scene.actions = "relative"), in action order: (axis, direction, label)
RELATIVE_MOVES: tuple[tuple[int, int, str], ...] = (
    (0, 1, "+x"),
    (0, -1, "-x"),
    (1, 1, "+y"),
    (1, -1, "-y"),
    (2, 1, "up"),
    (2, -1, "down"),
)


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


# the feature observation's components, in order ([scene] observation = "features";
# sim/features.py computes them, docs/simulator.md lists them)
FEATURE_NAMES: tuple[str, ...] = (
    "gripper_x", "gripper_y", "gripper_z", "engaged",
    "standing", "held", *(str(p) for p in TERMINAL_PLACES),
    "grasped_before", "grasp_level",
    "object_x", "object_y", "bin_x", "bin_y",
    "object_dx", "object_dy", "object_dz",
    "bin_dx", "bin_dy", "bin_from_object_dx", "bin_from_object_dy",
)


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


@dataclasses.dataclass(frozen=True)
class Rule:
    """One row of the seed report's reward table (``sim.rules`` applies them)."""

    number: int
    name: str
    reward: float
    ends: bool
    success: bool
    text: str
    condition: str | None  # the fact (``sim.rules.Facts`` field) that triggers it; None for the default rule
    place: Place | None  # where the object ends up when the rule ends the episode


# the reward table in priority order: the first rule whose condition holds decides;
# replays, CSVs and ``info["rule"]`` name a rule by its number
RULES: tuple[Rule, ...] = (
    Rule(1, "invalid_state", -10.0, True, False, "object outside the active space (invalid state)", "outside", Place.OUTSIDE),
    Rule(2, "toppled", -10.0, True, False, "object toppled", "toppled", Place.TOPPLED),
    Rule(3, "bin_displaced", -10.0, True, False, "bin displaced", "bin_displaced", Place.BIN_DISPLACED),
    Rule(4, "engaged_empty", -3.0, False, False, "gripper ends the action engaged and empty", "engaged_empty", None),
    Rule(5, "missed_bin", -3.0, False, False, "held object released but not into the bin", "released_outside_bin", None),
    Rule(6, "first_grasp", 5.0, False, False, "object grasped for the first time this episode", "first_grasp", None),
    Rule(7, "in_bin", 10.0, True, True, "object released into the bin, standing, bin in place", "released_in_bin", Place.IN_BIN),
    Rule(8, "default", -1.0, False, False, "anything else", None, None),
)
RULE_BY_NUMBER = {r.number: r for r in RULES}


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


class Scene(Protocol):
    """What users read from ``env.scene`` (a ``sim.config.SceneConfig``)."""

    max_actions: int
    bin_sight: int  # lattice steps within which the egocentric view sees the bin before the grasp (0: always)

    @property
    def features(self) -> bool: ...  # the observation is the feature vector (sim/features.py)

    @property
    def continuous(self) -> bool: ...  # uniform layouts: no exact state repeats between episodes

    def digest(self) -> str: ...


class TransitionResult(Protocol):
    """What ``transition`` returns (``sim.model.Transition``)."""

    reward: float
    obs: int

    @property
    def terminated(self) -> bool: ...

    @property
    def success(self) -> bool: ...


class LearningEnv(Protocol):
    """What training needs from an environment: the Gymnasium calls and labels."""

    observation_space: DiscreteSpace
    action_space: DiscreteSpace
    start_obs: int
    # start layouts: reset(options={"layout": k}) starts in layouts[k]; one layout
    # unless [scene.layout] is random
    layouts: tuple[LayoutInfo, ...]
    # the indices of ``layouts`` that training draws from, and those kept out of it
    # for ``test --layouts held-out`` (none unless scene.layout.held_out > 0)
    training_layouts: tuple[int, ...]
    held_out_layouts: tuple[int, ...]

    @property
    def scene(self) -> Scene: ...

    # where reset(options={"gripper": (ix, iy, iz)}) may start the gripper
    # (exploring starts): lattice indices
    @property
    def start_positions(self) -> tuple[tuple[int, int, int], ...]: ...

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[int, StepInfo]: ...

    def step(self, action: int) -> tuple[int, float, bool, bool, StepInfo]: ...

    def action_label(self, action: int) -> str: ...

    # the integer that records (replays, step records) keep for an observation: the
    # observation itself when it is one, else the state code whose feature vector it is
    def obs_index(self, obs: Any) -> int: ...

    # what the gripper sees in the state an observation names: the egocentric view's
    # digits (with the scene's bin_sight), whatever the observation (exploration keys);
    # with reach, a standing object's offset clipped to reach steps along each axis
    def seen_from_gripper(self, obs: Any, reach: int | None = None) -> tuple[int, ...]: ...

    # the moves that cannot leave the gripper's cell in the state obs names (booleans,
    # one per action; a row each for a 2-D batch of feature vectors)
    def blocked_actions(self, obs: Any) -> Any: ...


class PlanningEnv(LearningEnv, Protocol):
    """Also the exact model, for the solver and for measurement (never for learners
    that claim to be model-free or to learn their own model)."""

    reward_table: tuple[Rule, ...]

    def transition(self, obs: int, action: int) -> TransitionResult: ...

    def lower_bound(self, obs: int) -> int: ...

    def layout_start_obs(self, layout: int) -> int: ...

    def encode(self, state: Any) -> int: ...

    def decode(self, obs: int) -> Any: ...

    # the planning interface speaks in state codes (``start_obs``, ``transition``);
    # an agent's table is indexed by what it observes in them (the code itself
    # unless [scene] observation = "egocentric")
    def observe(self, code: int) -> int: ...


@runtime_checkable
class FastPlanningEnv(PlanningEnv, Protocol):
    """Optional: cheaper planning calls. The solver uses them when an environment
    has them (``isinstance(env, FastPlanningEnv)``) and ``transition`` otherwise;
    the answer is the same."""

    # ``transition``, or None when the action ends in a contact (always a
    # failure), without resolving it
    def plan_transition(self, obs: int, action: int) -> TransitionResult | None: ...

    # every action's outcome if it makes no contact, without physics, in action order
    def predict_transitions(self, obs: int) -> Sequence[TransitionResult]: ...


@runtime_checkable
class SharingEnv(PlanningEnv, Protocol):
    """Optional: hand the transitions simulated here to another process's
    environment of the same scene (parallel actors: what one actor simulated, no
    other simulates again). The entries are opaque and picklable; the cache is
    exact, so adding them never changes an outcome, only how fast it comes."""

    # from now on, keep what is simulated here for take_simulated
    def share_simulated(self) -> None: ...

    # the transitions simulated here since the last call
    def take_simulated(self) -> list[Any]: ...

    # cache another environment's entries; returns how many were new here
    def add_simulated(self, entries: list[Any]) -> int: ...

    # transitions simulated with physics in this process so far
    @property
    def simulated_count(self) -> int: ...

    # the size in bytes of a transition table shared in place by ``writers`` processes
    def shared_table_bytes(self, writers: int) -> int: ...

    # from now on, read what the others simulated from ``buffer`` (a shared mapping of
    # that size, e.g. a memfd) and write there, as ``writer``, what is simulated here;
    # returns the table, whose counters (stored, taken, duplicated, full) say what it did
    def share_through(self, buffer: memoryview, writer: int, writers: int) -> Any: ...

    # stop reading and writing the shared table (the caller unmaps it)
    def unshare(self) -> None: ...
