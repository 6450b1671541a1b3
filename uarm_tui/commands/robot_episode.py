"""The episode ``uarm-tui robot`` runs: a replay's steps, or a table's greedy episode."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any


@dataclasses.dataclass(frozen=True)
class Episode:
    """The step records to run, where the gripper starts, and what to call them."""

    steps: Any
    start: Any
    scene: Any
    source: Path
    summary: str
    success: bool


def episode_of(args: argparse.Namespace, measured: Any = None) -> Episode:
    """The replay's episode, or the table's greedy one (in the ``measured`` layout, if given)."""
    if args.replay is not None:
        from uarm_tui.replay.format import load_replay

        replay = load_replay(args.replay)
        o = replay.outcome
        h = replay.header
        summary = (
            f"{o['actions']} actions, {_outcome(o['success'], o['truncated'])}, return {o['return']:+g} "
            f"(agent {h['agent']}, seed {h['seed']}, episode {h['episode']:,})"
        )
        return Episode(replay.steps, replay.scene.start, replay.scene, Path(args.replay), summary, bool(o["success"]))
    return _greedy_episode(args.table, measured)


def _greedy_episode(table: Path | None, measured: Any = None) -> Episode:
    """The table's greedy episode, run in a fresh simulator of the table's scene (as ``test`` does); in the
    ``measured`` layout (``robot_layout``) it must succeed, or nothing is sent."""
    import random

    from uarm_tui.commands.common import default_table
    from uarm_tui.commands.robot_layout import place
    from uarm_tui.errors import UarmError
    from uarm_tui.learn.agents import make_agent
    from uarm_tui.learn.episode import run_episode
    from uarm_tui.learn.storage import load_table
    from uarm_tui.sim.env import PickPlaceEnv

    path = table if table is not None else default_table()
    loaded = load_table(path)
    env: Any = PickPlaceEnv(loaded.scene)
    agent = make_agent(loaded.agent, loaded.values, loaded.learn, env)  # env: what the learner reads of it (skip_blocked)
    # several lattice layouts and none measured: the first, as test and train's greedy test play it
    layout, where, options = (0 if len(env.layouts) > 1 else None), "", None
    if measured is None and loaded.scene.layout.uniform:  # reset would draw a layout nobody laid out on the table
        raise UarmError(
            "this table's scene draws a new layout every episode ([scene.layout] uniform): give --object X,Y and "
            "--bin X,Y, where they stand (mm in the arm's base frame)", path,
        )
    if measured is not None:
        placed = place(loaded.scene, env.layouts, measured, Path(path))
        layout, options = placed.layout, placed.options or None  # a uniform scene's positions go in reset's options
        where = f" in the measured layout ({measured.describe()}{'; ' + placed.note if placed.note else ''})"
    r = run_episode(env, agent, 0, 0.0, random.Random(0), learn=False, greedy=True, record=True, layout=layout,
                    reset_options=options)
    outcome = _outcome(r.success, r.truncated)
    if measured is not None and not r.success:
        raise UarmError(
            f"refused, nothing sent: the greedy episode{where} does not succeed: {outcome} after {r.actions} "
            f"actions (return {r.reward:+g}); the arm would repeat it", path,
        )
    summary = f"greedy episode{where}: {r.actions} actions, {outcome}, return {r.reward:+g}"
    return Episode(r.steps, loaded.scene.start, loaded.scene, Path(path), summary, bool(r.success))


def _outcome(success: bool, truncated: bool) -> str:
    return "success" if success else ("truncated" if truncated else "failure")
