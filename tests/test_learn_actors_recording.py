"""Until the first success every training episode is recorded for its replay, and most
fail: an actor (rounds or actor-learner) sends the steps of such an episode only if it
succeeded. Checked through the public run against what the same run sends when told to
keep every episode's steps, and, in rounds, against the serial run's own records."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from uarm_tui.learn.actors.local import LocalActors
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import RECORD_IF_SUCCESS
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import make_env

EPISODES = 600
SEED = 0  # in rounds of 2 actors, learn rate 1, its first success comes at episode 504


def played(mode: str, actors: int, record) -> list:
    learn = LearnConfig(actors=actors, actor_mode=mode, max_episodes=EPISODES, min_episodes=EPISODES, learn_rate=1.0)
    run = TrainingRun(make_env(SceneConfig()), RunState(learn, SEED, "qlearning"))
    try:
        return list(run.episodes(record=lambda k: record(run)))
    finally:
        run.close()


def until_first_success(run) -> "bool | str":
    return RECORD_IF_SUCCESS if run.progress.first_success is None else False


@pytest.mark.parametrize("mode", ["rounds", "hogwild"])
def test_an_actor_sends_a_failed_episode_s_steps_only_when_asked_for_every_one(mode):
    if mode == "hogwild" and not hasattr(os, "memfd_create"):
        pytest.skip("memfd_create (Linux)")
    some = played(mode, 2, until_first_success)
    first = next((r.episode for r in some if r.success), EPISODES + 1)
    asked = [r for r in some if r.episode <= first and r.actor]  # actor 0 of hogwild is the run's own process
    failed = [r for r in asked if not r.success]
    assert failed and all(r.steps is None for r in failed)  # there were failures, and none travelled
    assert all(r.steps is not None and len(r.steps) == r.actions for r in asked if r.success)
    every = played(mode, 2, lambda run: True)
    assert all(r.steps is not None and len(r.steps) == r.actions for r in every)
    if mode == "rounds":  # byte-identical for a seed and N: the first success keeps the steps it always had
        assert first <= EPISODES
        assert tuple(some[first - 1].steps) == tuple(every[first - 1].steps)


class HoldingActors(LocalActors):
    """Local actors whose actor 0 is heard only after actor 1 has replied ``hold``
    times: async episodes are numbered as they arrive, so actor 0's first batch is
    applied under numbers other than those it was handed out with."""

    hold = 3

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.heard_from_1 = 0

    def ready(self, timeout: float) -> list[int]:
        ready = super().ready(timeout)
        return [i for i in ready if i != 0 or self.heard_from_1 >= self.hold]

    def collect(self, i: int):
        self.heard_from_1 += i == 1
        return super().collect(i)


def test_async_every_kth_replays_survive_episodes_numbered_as_they_arrive(tmp_path, monkeypatch):
    """``--record-every 10`` in async mode: episodes 10, 20, 30 and 40 each get their
    replay however the actors' replies are ordered (the actors cannot know which
    episode will be the 10th, so they keep every one's steps)."""
    import json

    from cli_helpers import cli
    from uarm_tui.commands import train as train_command

    monkeypatch.chdir(tmp_path)
    held: list[HoldingActors] = []

    def host_actors(run_, ray):
        def factory(specs, full):
            held.append(HoldingActors(specs, full))
            return held[-1]

        run_.host_actors(factory)

    monkeypatch.setattr(train_command, "host_actors", host_actors)
    rc, out, err = cli(
        "train", "--json", "--seed", "5", "--actors", "2", "--async", "--episodes", "40", "--record-every", "10",
        "--out-dir", "out", "--replays-dir", "r",
    )
    assert rc == 0, err
    result = json.loads(out)
    assert held and held[0].heard_from_1 >= HoldingActors.hold
    every = sorted(json.loads(Path(p).read_text().splitlines()[0])["episode"] for p in result["replays"]
                   if "-every" in Path(p).name)
    assert every == [10, 20, 30, 40]
