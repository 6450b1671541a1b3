"""Deterministic actors on one machine read each other's transitions from one shared
table (sim/shared_transitions.py) instead of pickles: the run is the same, with less
physics, and nothing simulated travels in a reply."""

from __future__ import annotations

from uarm_tui.learn.actors.local import LocalActors
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import make_env

EPISODES = 160


def run_rounds(share: bool) -> tuple[list, dict, list[bytes], bool]:
    replies: list[bytes] = []
    tables: list[bool] = []

    class Watching(LocalActors):
        def _reply(self, i, data):
            batch = super()._reply(i, data)
            replies.append(batch.simulated)
            tables.append(self.table is not None)
            return batch

    learn = LearnConfig(actors=2, max_episodes=EPISODES, min_episodes=EPISODES)
    run = TrainingRun(make_env(SceneConfig()), RunState(learn, 5, "qlearning"))
    run.host_actors(Watching)
    run.actors.share_simulated = share
    rows = [(r.episode, r.reward, r.actions, r.success) for r in run.episodes()]
    stats = run.actor_stats
    run.close()
    return rows, {"physics": stats.physics, "duplicated": stats.duplicated}, replies, all(tables)


def test_actors_on_one_shared_table_give_the_same_run_with_less_physics_and_no_pickled_transitions():
    shared_rows, shared, replies, on_table = run_rounds(True)
    own_rows, own, _, off_table = run_rounds(False)
    assert on_table and not off_table and not any(replies)  # the shared table was there; no reply carried transitions
    assert shared_rows == own_rows and len(shared_rows) == EPISODES
    assert shared["physics"] < own["physics"]  # each actor simulated only what neither had
