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


def episode_of(args: argparse.Namespace) -> Episode:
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
    return _greedy_episode(args.table)


def _greedy_episode(table: Path | None) -> Episode:
    """The table's greedy episode, run in a fresh simulator of the table's scene (as ``test`` does)."""
    import random

    from uarm_tui.commands.common import default_table
    from uarm_tui.learn.agents import make_agent
    from uarm_tui.learn.episode import run_episode
    from uarm_tui.learn.storage import load_table
    from uarm_tui.sim.env import PickPlaceEnv

    path = table if table is not None else default_table()
    loaded = load_table(path)
    env = PickPlaceEnv(loaded.scene)
    agent = make_agent(loaded.agent, loaded.values, loaded.learn)
    r = run_episode(env, agent, 0, 0.0, random.Random(0), learn=False, greedy=True, record=True)
    summary = f"greedy episode: {r.actions} actions, {_outcome(r.success, r.truncated)}, return {r.reward:+g}"
    return Episode(r.steps, loaded.scene.start, loaded.scene, Path(path), summary, bool(r.success))


def _outcome(success: bool, truncated: bool) -> str:
    return "success" if success else ("truncated" if truncated else "failure")
