"""What the scene view draws: a snapshot, the gripper's trail, a caption.

Training (animated mode) and replays both animate a move from a recorded
:class:`~uarm_tui.learn.episode.StepRecord`, so both use :func:`move_frames`
and agree on what a move looks like. No textual import: the training worker
builds frames on its own thread.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from uarm_tui.replay.frames import start_snapshot, step_snapshot
from uarm_tui.replay.schema import DRAWN
from uarm_tui.sim.factory import SceneSnapshot
from uarm_tui.sim.interface import Place, Point
from uarm_tui.numbers import signed

__all__ = ["SceneFrame", "start_snapshot", "snapshot_of", "caption_of", "move_frames", "rule_text", "layout_text", "layout_name"]


@dataclasses.dataclass(frozen=True)
class SceneFrame:
    """One picture of the scene. ``trail`` is the gripper's path so far in the
    current move (empty between moves)."""

    snapshot: SceneSnapshot
    trail: tuple[Point, ...] = ()
    caption: str = ""
    target: Point | None = None  # play mode: where the next move would go
    layout: dict[str, Any] | None = None  # the episode's start layout (``info["layout"]``), random scenes only


def layout_name(layout: dict[str, Any], uniform: bool = False) -> str:
    """``layout 3``; in a uniform scene ``drawn layout`` (a training episode's own,
    index -1) or ``check layout 3`` (one of the check sample, ``env.layouts``)."""
    if not uniform:
        return f"layout {layout['index']}"
    return "drawn layout" if layout["index"] == DRAWN else f"check layout {layout['index']}"


def layout_text(layout: dict[str, Any], uniform: bool = False) -> str:
    """``layout 3: object (-0.28, -0.10) · bin (-0.23, -0.09)``; numbered from 0,
    as ``solve --layouts``, ``test --layouts`` and ``reset(options={"layout": 3})``.
    A uniform scene's positions are continuous: to the millimetre."""
    (ox, oy), (bx, by) = layout["object"], layout["bin"]
    d = 3 if uniform else 2
    return f"{layout_name(layout, uniform)}: object ({ox:+.{d}f}, {oy:+.{d}f}) · bin ({bx:+.{d}f}, {by:+.{d}f})"


def snapshot_of(rec: Any) -> SceneSnapshot:
    """The scene after a recorded step (a ``StepRecord``).

    An episode that ends while the object is carried (the bin pushed by it, say)
    leaves the object in the closed gripper, but its place then names the
    failure, not ``held``: it is drawn held, where the physics left it, rather
    than floating on its own."""
    snap = step_snapshot(rec)
    return dataclasses.replace(snap, holding=True) if still_in_hand(snap) else snap


def still_in_hand(s: SceneSnapshot) -> bool:
    """Is the object hanging in the engaged gripper although its place is not ``held``?"""
    if s.holding or not s.engaged or s.object is None or s.object_status in (Place.STANDING, Place.IN_BIN, Place.TOPPLED):
        return False
    (ox, oy, oz), (gx, gy, gz) = s.object, s.gripper
    return abs(ox - gx) < 1e-6 and abs(oy - gy) < 1e-6 and 1e-9 < oz < gz + 1e-9


def caption_of(rec: Any, total: int | None = None, chooser: str | None = None) -> str:
    """``step 3/5: move (...) · exploited · reward -1 (rule 8 default)``; ``chooser``
    replaces explored/exploited (a person's own choice)."""
    of = f"/{total}" if total else ""
    how = chooser or ("explored" if rec.explored else "exploited")
    return f"step {rec.index}{of}: {rec.label} · {how} · reward {signed(rec.reward)} (rule {rec.rule} {rec.rule_name})"


def move_frames(before: SceneSnapshot, rec: Any, n_frames: int, caption: str = "") -> list[SceneFrame]:
    """Frames of the gripper travelling ``rec.path``, ending with the outcome.

    A held object travels with the gripper; everything else stays put until the
    final frame, which shows where the physics left it (toppled, in the bin...).
    """
    final = SceneFrame(snapshot_of(rec), tuple(rec.path), caption)
    path = tuple(rec.path)
    if n_frames <= 1 or len(path) < 2:
        return [final]
    carried = before.holding and before.object is not None
    offset = tuple(o - g for o, g in zip(before.object, before.gripper)) if carried else None
    picks = sorted({round(i * (len(path) - 1) / n_frames) for i in range(1, n_frames)})
    frames = []
    for i in picks:
        g = path[i]
        obj = tuple(gv + ov for gv, ov in zip(g, offset)) if offset is not None else before.object
        snap = dataclasses.replace(before, gripper=g, object=obj, object_status=Place.HELD if carried else before.object_status)
        frames.append(SceneFrame(snap, path[: i + 1], caption))
    frames.append(final)
    return frames


def rule_text(number: int) -> str:
    """The reward rule's wording (``anything else``), for the step panels."""
    from uarm_tui.sim.interface import RULE_BY_NUMBER

    return RULE_BY_NUMBER[number].text
