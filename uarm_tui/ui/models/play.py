"""Play mode without Textual: a person chooses every action of one episode.

With the report's lattice actions the person steers a target cursor over the
lattice's move targets and sends the gripper there; with relative moves
(``[scene] actions = "relative"``) each key is one step along an axis (``step_move``);
either way the person engages and disengages too; every action goes through the same
environment and physics as training (an environment of its own, so the
training worker's is never touched). At the end the episode is compared with
the exact optimum and with the current greedy policy, and it can be saved as a
replay whose agent is ``human``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import EpisodeResult, StepRecord, reset_seed, step_record
from uarm_tui.replay.schema import DRAWN, HUMAN  # HUMAN: the replay's agent
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import PickPlaceEnv, layout_env
from uarm_tui.ui.models.frames import SceneFrame, caption_of, snapshot_of, start_snapshot
from uarm_tui.numbers import count, signed

if TYPE_CHECKING:
    from uarm_tui.learn.values import LearnedValues
    from uarm_tui.sim.factory import SceneModel

PLAY_TAG = "play"  # the replay's tag
CHOOSER = "chosen by you"


@dataclasses.dataclass(frozen=True)
class Score:
    """Actions and return of one episode, as the comparison line shows them."""

    actions: int
    reward: float
    success: bool

    def text(self, who: str) -> str:
        return f"{who}: {count(self.actions)} actions, {signed(self.reward)}" + ("" if self.success else " (no success)")

    def short(self, who: str) -> str:
        return f"{who}: {count(self.actions)}, {signed(self.reward)}" + ("" if self.success else " (no success)")


def comparison(you: Score, optimum: Score, arm: Score | None) -> str:
    """``you: 7 actions, +8 · optimum: 5, +12 · the arm: 5, +12``."""
    parts = [you.text("you"), optimum.short("optimum")]
    if arm is not None:
        parts.append(arm.short("the arm"))
    return " · ".join(parts)


class PlayEpisode:
    """One episode played by keys: a cursor over the move targets, and actions."""

    def __init__(self, scene: SceneConfig, seed: int, episodes: int = 0) -> None:
        self.scene = scene
        self.env = PickPlaceEnv(scene)
        self.lattice = self.env.lattice
        # a random scene: the layout this seed draws; a uniform one: the layout training's next episode
        # (after ``episodes``) draws, so a play after more training is a new one (reset(seed) would be check layout 0)
        draw = reset_seed(seed, episodes + 1) if scene.layout.uniform else seed
        self.obs, info = self.env.reset(seed=draw)
        self.layout = info["layout"]
        self.records: list[StepRecord] = []
        self.reward = 0.0
        self.done = False
        self.success = False
        self.truncated = False
        self.rule = 0
        self.snapshot = start_snapshot(scene, self.layout if scene.layout.random else None)
        ix, iy, iz = self.lattice.cell_indices(self.lattice.cell_of_point(info["gripper"]))
        self.cursor = self._clamp(ix, iy, iz)

    # --- the cursor ------------------------------------------------------------------
    def _clamp(self, ix: int, iy: int, iz: int) -> tuple[int, int, int]:
        tx, ty, tz = self.lattice.target_shape  # move targets are the interior points 1..t
        return min(max(ix, 1), tx), min(max(iy, 1), ty), min(max(iz, 1), tz)

    def move_cursor(self, dx: int, dy: int, dz: int) -> None:
        ix, iy, iz = self.cursor
        self.cursor = self._clamp(ix + dx, iy + dy, iz + dz)

    @property
    def relative(self) -> bool:
        """Relative moves: no target cursor, one step per key (``step_move``)."""
        return self.lattice.relative

    @property
    def target_action(self) -> int:
        if self.relative:
            raise RuntimeError("relative moves have no target: use step_move")
        return self.lattice.move_action(*self.cursor)

    @property
    def target(self) -> tuple[float, float, float] | None:
        """Where ``move`` would send the gripper (``None`` with relative moves)."""
        return None if self.relative else self.lattice.target(self.target_action)

    @property
    def gripper_cell(self) -> int:
        return self.lattice.cell_of_point(self.snapshot.gripper)

    def blocked_moves(self) -> tuple[str, ...]:
        """Relative moves: the names (``+x``, ``up``...) of the steps that cannot leave
        the gripper's cell (they cost a move and leave it where it is)."""
        if not self.relative or self.done:
            return ()
        from uarm_tui.sim.interface import RELATIVE_MOVES

        return tuple(RELATIVE_MOVES[a][2] for a in self.lattice.blocked_moves(self.gripper_cell))

    # --- acting ------------------------------------------------------------------------
    def step(self, action: int) -> StepRecord:
        """Take ``action`` (the person's choice) in the environment."""
        if self.done:
            raise RuntimeError("the episode is over")
        obs = self.obs
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        q = (0.0,) * self.lattice.n_actions  # a person has no Q-values
        rec = step_record(self.env, len(self.records) + 1, action, False, reward, info, obs, next_obs, q)
        self.records.append(rec)
        self.obs = next_obs
        self.reward += float(reward)
        self.rule = int(info["rule"])
        self.snapshot = snapshot_of(rec)
        if terminated or truncated:
            self.done = True
            self.success = bool(info["is_success"])
            self.truncated = bool(truncated and not terminated)
        return rec

    def move(self) -> StepRecord:
        return self.step(self.target_action)

    def step_move(self, axis: int, sign: int) -> StepRecord:
        """Relative moves: one lattice step along ``axis`` (0 x, 1 y, 2 z) in direction ``sign``."""
        return self.step(self.lattice.relative_action(axis, sign))

    def engage(self) -> StepRecord:
        return self.step(self.lattice.engage)

    def disengage(self) -> StepRecord:
        return self.step(self.lattice.disengage)

    # --- what it shows and leaves ---------------------------------------------------------
    def frame(self) -> SceneFrame:
        """The scene after the last action, with the cursor's target marked."""
        layout = self.layout if len(self.env.layouts) > 1 else None  # random layouts: where this one put the bin
        if not self.records:
            return SceneFrame(self.snapshot, caption="your move", target=self.target, layout=layout)
        rec = self.records[-1]
        caption = caption_of(rec, chooser=CHOOSER)
        return SceneFrame(self.snapshot, tuple(rec.path), caption, target=None if self.done else self.target, layout=layout)

    def score(self) -> Score:
        return Score(len(self.records), self.reward, self.success)

    def result(self) -> EpisodeResult:
        """The episode as a recorded result (no exploration: every action was chosen)."""
        return EpisodeResult(
            0, self.success, self.reward, len(self.records), 0, 0.0, self.rule, self.truncated, tuple(self.records),
            layout=self.layout["index"], layout_info=self.layout,  # a drawn layout's replay needs where it was
        )

    @property
    def drawn(self) -> bool:
        """Was the layout drawn for this episode (a uniform scene: not one of ``env.layouts``)?"""
        return self.layout["index"] == DRAWN


def benchmarks(
    scene: SceneConfig, learn: LearnConfig, seed: int, agent: str, table: "LearnedValues | None", layout: int = 0,
    drawn: tuple["SceneModel", dict] | None = None,
) -> tuple[Score, Score | None]:
    """The exact optimum of the scene and the greedy episode of ``table`` (a private
    copy), each on an environment of its own. Takes a moment (the solver): call it
    off the event loop. ``drawn``: (a model of the scene, the layout) of a uniform
    scene's drawn layout, which no ``layout`` index names."""
    from uarm_tui.learn.episode import greedy_within
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState

    env = PickPlaceEnv(scene) if drawn is None else layout_env(drawn[0], drawn[1]["object"], drawn[1]["bin"])
    k = 0 if drawn is not None else layout
    run = TrainingRun(env, RunState(learn, seed, agent, table))
    best = run.optima[k]  # the played layout's own optimum
    optimum = Score(best.least_actions, best.best_return, True)
    if table is None:
        return optimum, None
    if drawn is not None:  # reset() would draw another layout: walk this one's model, as the greedy checks do
        success, actions, ret = greedy_within(env, run.learner, scene.max_actions, 0)
        return optimum, Score(actions, ret, success)
    g = run.test_episode(layout=layout if run.layouts > 1 else None)
    return optimum, Score(g.actions, g.reward, g.success)


def save_play_replay(directory: Path, play: PlayEpisode, learn: LearnConfig, seed: int, episodes: int) -> Path:
    """Save the played episode as a replay (agent ``human``) under a fresh name."""
    from uarm_tui.replay.recorder import ReplayRecorder

    recorder = ReplayRecorder(directory, scene=play.scene, learn=learn, seed=seed, agent=HUMAN)
    return recorder.save(play.result(), PLAY_TAG, episode=episodes, stem=f"{HUMAN}-seed{seed}-{PLAY_TAG}")
