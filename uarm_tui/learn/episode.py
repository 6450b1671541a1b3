"""Running one episode through the Gymnasium interface, optionally recording every step."""

from __future__ import annotations

import dataclasses
import hashlib
import random
from collections.abc import Sequence
from typing import Any, Callable

from uarm_tui.learn.learner import Learner
from uarm_tui.sim.interface import BinPose, LayoutInfo, LearningEnv, Outcome, Place, PlanningEnv, Point, StepInfo


Agent = Learner  # what the loop has always called it: the one declared seam (learn/learner.py)


@dataclasses.dataclass(frozen=True)
class StepRecord:
    """One action of a recorded episode: what was chosen, what happened, where things were."""

    index: int
    action: int
    label: str
    explored: bool
    reward: float
    rule: int
    rule_name: str
    obs: int
    next_obs: int
    q_values: tuple[float, ...]
    gripper: Point
    engaged: bool
    holding: bool
    object: Point | None
    object_status: str
    bin: BinPose
    path: tuple[Point, ...]


@dataclasses.dataclass(frozen=True)
class EpisodeResult:
    """One finished episode. ``greedy`` marks a test episode of the greedy policy
    (no exploration, no learning); training episodes count from 1."""

    episode: int
    success: bool
    reward: float
    actions: int
    explorations: int
    epsilon: float
    rule: int
    truncated: bool
    steps: Sequence[StepRecord] | None = None
    greedy: bool = False
    layout: int = 0  # the start layout's index (always 0 for a fixed scene)
    start: tuple[int, int, int] | None = None  # the gripper's start lattice point, if not the scene's (exploring starts)
    layout_info: LayoutInfo | None = None  # the start layout's positions, as reset's info["layout"] gave them
    actor: int | None = None  # which parallel actor played it (None: the learner itself)
    rng: str | None = None  # its generator's seed, when not episode_seed(run seed, episode) (async actors)

    @property
    def outcome(self) -> Outcome:
        return Outcome.of(self.success, self.truncated)


class LazySteps(Sequence):
    """Step records built only when read: training keeps the raw facts of every
    episode until its first success, but saves just one of them as a replay."""

    def __init__(self, env: LearningEnv, raw: list[tuple]) -> None:
        self._env: LearningEnv | None = env
        self._raw = raw
        self._built: tuple[StepRecord, ...] | None = None

    def _records(self) -> tuple[StepRecord, ...]:
        if self._built is None:
            env = self._env
            assert env is not None
            self._built = tuple(step_record(env, *r) for r in self._raw)
            self._env = None
            self._raw = []
        return self._built

    def __getitem__(self, i):  # type: ignore[override]
        return self._records()[i]

    def __len__(self) -> int:
        return len(self._built) if self._built is not None else len(self._raw)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Sequence) and tuple(self) == tuple(other)

    def __repr__(self) -> str:
        return f"LazySteps({len(self)} steps)"


RECORD_IF_SUCCESS = "if-success"  # a record decision: keep the steps only if the episode succeeds


RecordChoice = Callable[[int], "bool | str"]  # does episode k keep its steps: True, False or RECORD_IF_SUCCESS


def record_decision(record: "RecordChoice | None", episode: int) -> "bool | str":
    """What ``record`` (a run's choice, or None: record nothing) says of ``episode``,
    as an :class:`~uarm_tui.learn.actors.messages.Assignment` carries it."""
    return (record(episode) or False) if record is not None else False


def steps_to_send(r: EpisodeResult, record: "bool | str") -> "tuple[StepRecord, ...] | None":
    """The step records that the process which played ``r`` sends to the one that keeps
    them, built (the receiver's env need not rebuild them): none where ``record`` was
    :data:`RECORD_IF_SUCCESS` and the episode failed. Until the first success every
    episode is recorded for its replay, and most fail: building and pickling their
    steps cost an actor more than playing them."""
    if r.steps is None or (record == RECORD_IF_SUCCESS and not r.success):
        return None
    return tuple(r.steps)


def episode_seed(seed: int, episode: int) -> str:
    """Each episode's generator is seeded from (run seed, episode number), so a
    resumed run draws exactly what an uninterrupted one would."""
    return f"uarm-tui:{seed}:{episode}"


def reset_seed(seed: int, episode: int) -> int:
    """The seed of episode ``episode``'s ``env.reset`` (its start layout), from the
    same (run seed, episode number), independent of the agent's generator."""
    digest = hashlib.sha256(f"{episode_seed(seed, episode)}:reset".encode()).digest()
    return int.from_bytes(digest[:8], "little")


def exploring_positions(env: Any, learn: Any) -> Sequence[tuple[int, int, int]]:
    """The starts exploring starts draw from: the env's at the scene's start height,
    or (``learn.exploring_heights``) all it offers (a continuous scene's every
    height above the object), in the env's order either way."""
    starts = env.start_positions
    if learn.exploring_heights:
        return starts
    iz = int(round(env.scene.start[2] / env.scene.step))  # z starts at 0 (the floor)
    return [p for p in starts if p[2] == iz] or starts


def exploring_start(seed: int, episode: int, share: float, starts: Sequence[tuple[int, int, int]]) -> tuple[int, int, int] | None:
    """Where episode ``episode``'s gripper starts under exploring starts: with
    probability ``share`` one of ``starts`` (uniformly), else ``None`` (the scene's
    start). Its own generator, from (run seed, episode), so the episode's other
    draws are what they would be without it."""
    if share <= 0.0 or not starts:
        return None
    rng = random.Random(f"{episode_seed(seed, episode)}:start")
    return starts[rng.randrange(len(starts))] if rng.random() < share else None


def run_episode(
    env: LearningEnv,
    agent: Agent,
    episode: int,
    epsilon: float,
    rng: random.Random,
    learn: bool = True,
    greedy: bool = False,
    record: bool = False,
    on_step: Callable[[StepRecord], None] | None = None,
    reset_seed: int | None = None,
    layout: int | None = None,
    gripper: tuple[int, int, int] | None = None,
    on_transition: Callable[[Any, int, float, Any, bool], None] | None = None,
    reset_options: dict[str, Any] | None = None,
) -> EpisodeResult:
    """Play one episode. ``greedy`` uses the test policy (no exploration, no
    random ties); ``record`` keeps a :class:`StepRecord` per action. The start
    layout is ``layout``, or drawn by the environment from ``reset_seed``; the
    gripper starts at the scene's start, or at lattice point ``gripper``.
    ``on_transition(obs, action, reward, next_obs, terminated)`` hears every step
    (an actor's way of handing its experience to the learner). ``reset_options``
    go to ``env.reset`` as they are (``test --noise``: a uniform layout and where
    the policy is told the object is)."""
    options: dict[str, Any] = dict(reset_options or {})
    if layout is not None:
        options["layout"] = layout
    if gripper is not None:
        options["gripper"] = gripper
    obs, info = env.reset(seed=reset_seed, options=options or None)
    info_at_reset = info
    start_layout = info["layout"]["index"] if "layout" in info else 0
    if learn:
        agent.begin_episode()
    total = 0.0
    explorations = 0
    raw: list[tuple] = []
    keep = record or on_step is not None
    n = 0
    rule = 0
    truncated = False
    success = False
    while True:
        if greedy:
            action, explored = agent.greedy(obs), False
        else:
            action, explored = agent.act(obs, epsilon, rng)
        q_before = tuple(agent.values.action_values(obs).tolist()) if keep else ()
        next_obs, reward, terminated, truncated, info = env.step(action)
        if learn:
            agent.learn(obs, action, reward, next_obs, terminated)
        if on_transition is not None:
            on_transition(obs, action, reward, next_obs, terminated)
        n += 1
        total += reward
        explorations += explored
        rule = info["rule"]
        if record:
            raw.append((n, action, explored, reward, info, obs, next_obs, q_before))
        if on_step is not None:
            on_step(step_record(env, n, action, explored, reward, info, obs, next_obs, q_before))
        obs = next_obs
        if terminated or truncated:
            success = bool(info["is_success"])
            break
    steps = LazySteps(env, raw) if record else None
    used = 0.0 if greedy else agent.behaviour_epsilon(epsilon)  # what the behaviour policy really used
    return EpisodeResult(
        episode, success, total, n, explorations, used, rule, truncated, steps, greedy=greedy, layout=start_layout,
        start=None if gripper is None else tuple(gripper),  # type: ignore[arg-type]
        layout_info=info_at_reset.get("layout"),
    )


def greedy_within(env: PlanningEnv, agent: Agent, limit: int, layout: int | None = None) -> tuple[bool, int, float]:
    """``(success, actions, return)`` of the greedy policy (from ``layout``'s start),
    giving up after ``limit`` actions: the cheap check behind "is the greedy policy
    optimal yet?" (an optimal episode is never longer than the optimum). It walks
    the environment's model (``transition``), so the episode the environment is in,
    and what a dashboard draws of it, stay as the training episode left them."""
    obs = env.start_obs if layout is None else env.layout_start_obs(layout)
    total = 0.0
    for n in range(1, limit + 1):
        t = env.transition(obs, agent.greedy(env.observe(obs)))
        total += t.reward
        if t.terminated:
            return bool(t.success), n, total
        obs = t.obs
    return False, limit, total


def step_record(
    env: LearningEnv, n: int, action: int, explored: bool, reward: float, info: StepInfo, obs: int, next_obs: int, q: tuple
) -> StepRecord:
    """The one way a step becomes a record, for recording and for verifying a
    replay alike. Positional and without copies: it runs for every recorded step."""
    state = info["state"]
    place = state["object"]
    return StepRecord(
        n,
        action,
        env.action_label(action),
        explored,
        float(reward),
        info["rule"],
        info["rule_name"],
        env.obs_index(obs),
        env.obs_index(next_obs),
        q,
        info["gripper"],
        state["engaged"],
        place == Place.HELD,
        info["object"],
        str(place),
        info["bin"],
        info["path"],
    )
