"""What the training screen draws about "now" (:class:`LiveFrame`), and the scene
pictures of a run's starts and ends that frames carry."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from uarm_tui.learn.run_state import Progress
from uarm_tui.numbers import count, plural, signed
from uarm_tui.sim.interface import Outcome
from uarm_tui.ui.models.frames import SceneFrame, start_snapshot
from uarm_tui.ui.models.heatmap_model import HeatViews
from uarm_tui.ui.models.layout_models import LayoutModels, drawn
from uarm_tui.ui.models.history import EpisodeSummary
from uarm_tui.ui.models.pickmap_model import PickMap

if TYPE_CHECKING:
    from uarm_tui.sim.factory import PickPlaceEnv


@dataclasses.dataclass(frozen=True)
class LiveFrame:
    """Everything the training screen draws about "now": immutable, built on the worker."""

    scene: SceneFrame
    heat: HeatViews  # both heatmap views of the values at this moment
    table_rows: int  # visited states (len of the values)
    q_obs: int  # the observation whose Q-values the heatmap shows
    chosen: int | None
    progress: Progress
    epsilon: float
    in_episode: bool
    picks: PickMap | None = None  # the greedy policy on every layout, as last measured
    distances: tuple[tuple[int, float], ...] = ()  # (episode, max |Q - Q*| on the greedy path)
    qstar_note: str = ""  # why there are no distances (Q* computing, too large, off)
    actors: tuple[int, ...] = ()  # parallel actors: the episodes each has contributed to this run (empty: serial)


def ready_frame(env: "PickPlaceEnv", caption: str) -> SceneFrame:
    """The picture before any episode: in a scene with several layouts, the first
    one's (layout 0, whose start the heatmap shows too), not the scene file's base."""
    layout = dict(env.layouts[0]) if len(env.layouts) > 1 else None
    return SceneFrame(start_snapshot(env.scene, layout), caption=caption, layout=layout)


def layout_now(env: "PickPlaceEnv") -> dict[str, Any] | None:
    """The current episode's start layout, in a scene with several (else ``None``):
    in a uniform scene, the one drawn for it (index -1), never ``layouts[-1]``."""
    if len(env.layouts) < 2:
        return None
    return dict(env.episode_layout)


def start_of(env: "PickPlaceEnv", layout: dict[str, Any] | None, models: LayoutModels | None = None) -> int:
    """The start state code of ``layout`` (the scene's start when there is one
    layout); the values are read at ``env.observe`` of it. A drawn layout (index
    -1) has its code in a model of its own (``models``, ``layout_models.py``)."""
    if layout is None:
        return env.start_obs
    if drawn(layout):
        return (models or LayoutModels(env)).start(layout)
    return env.layout_start_obs(layout["index"])


def after_batch(env: "PickPlaceEnv", last: EpisodeSummary) -> SceneFrame:
    """The picture after a batch: where the last episode ended, or, when actors
    played it in their own processes (this env never moved), the next start."""
    caption = episode_caption(last)
    if last.actor is not None:
        return ready_frame(env, f"{caption} (played by actor {last.actor}; shown: the start)")
    return SceneFrame(env.snapshot(), caption=caption, layout=layout_now(env))


def episode_caption(s: EpisodeSummary) -> str:
    return f"episode {count(s.episode)}: {Outcome.of(s.success, s.truncated)}, reward {signed(s.reward)} in {plural(s.actions, 'action')}"
