"""Parallel actors under faults: Ctrl-C finishes the round, saves consistent files, exits
130 and resumes with ``--table --force``; an actor process killed mid-run is started
again and the run is the run it would have been. (The rest: test_learn_actors.py.)"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from uarm_tui.learn.actors.local import LocalActors
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState
from uarm_tui.learn.storage import load_table, table_checksum
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import make_env

from cli_helpers import cli
from test_learn_actors import K, round_actor, rows, table_bytes, train
from test_reliability_interrupts import LONG, TIMEOUT, Proc, assert_consistent

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")


# --- 3. Ctrl-C and resume -------------------------------------------------------------------
def test_ctrl_c_finishes_the_round_saves_consistent_files_and_resumes(work):
    out, n, pause = work / "out", 2, 250
    proc = Proc(work, "train", "--seed", "4", "--actors", str(n), "--no-replays", "--quiet", "--out-dir", "out", "--name", "cut",
                "--episodes", "600", *LONG, UARM_TUI_PAUSE_AT_EPISODE=str(pause))
    proc.wait_marker()
    proc.signal(signal.SIGINT)
    rc, stdout, err = proc.finish()
    assert rc == 130, err
    assert "Traceback" not in err
    stopped = -(-pause // (n * K)) * n * K  # the end of the round episode 250 belongs to: 256
    assert f"{stopped} episodes (interrupted)" in stdout
    assert f"interrupted after episode {stopped}" in err
    assert_consistent(out, "cut", stopped)  # the CSV's last episode is the table's count, the sha256 matches
    assert load_table(out / "cut.npz").manifest["stop_reason"] == "interrupted"
    assert [int(r[-1]) for r in rows(out / "cut.episodes.csv")] == [round_actor(e, n) for e in range(1, stopped + 1)]

    rc, _, err = cli("train", "--table", "out/cut.npz", "--force", "--episodes", str(600 - stopped), "--no-replays", "--json",
                     "--out-dir", "out")
    assert rc == 0, err
    assert_consistent(out, "cut", 600)
    resumed = rows(out / "cut.episodes.csv")
    assert len(resumed[0]) == 8  # still the actor column
    # the resumed run hands out rounds from episode 257 on, actor 0 first
    assert [int(r[-1]) for r in resumed] == [round_actor(e, n) for e in range(1, 601)]

    whole = train("--seed", "4", "--actors", str(n), "--episodes", "600", *LONG, "--no-replays", "--out-dir", "out", "--name", "whole")
    uninterrupted = rows(whole["csv"])
    # every round starts from the learner's values exactly, and Ctrl-C finishes the round:
    # the resumed run is the uninterrupted one, row for row, table for table
    assert resumed == uninterrupted
    with np.load(out / "cut.npz", allow_pickle=False) as cut, np.load(whole["table"], allow_pickle=False) as ref:
        assert all(cut[m].tobytes() == ref[m].tobytes() for m in ("states", "values"))


@pytest.mark.parametrize("mode", [[], ["--async"]], ids=["rounds", "async"])
def test_ctrl_c_at_a_terminal_reaches_every_process_and_only_the_learner_acts_on_it(work, mode):
    """A terminal's Ctrl-C goes to the whole process group: the actors (and their fork
    server) ignore it, and the learner finishes the batch it has, saves and exits 130.
    Async applies an actor's K episodes together, so it also stops on a multiple of K."""
    marker = work / "paused"
    env = dict(os.environ, UARM_TUI_PAUSE_AT_EPISODE="100", UARM_TUI_PAUSE_MARKER=str(marker), UARM_TUI_PAUSE_SECONDS="60")
    p = subprocess.Popen(
        [sys.executable, "-m", "uarm_tui", "train", "--seed", "4", "--actors", "2", *mode, "--no-replays", "--json",
         "--out-dir", "out", "--name", "cut", "--episodes", "600", *LONG],
        cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )
    deadline = time.monotonic() + TIMEOUT
    while not marker.exists():
        assert p.poll() is None and time.monotonic() < deadline, p.communicate()
        time.sleep(0.01)
    os.killpg(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=TIMEOUT)
    assert p.returncode == 130, err
    assert "Traceback" not in err
    result = json.loads(out)
    stopped = -(-100 // (2 * K)) * 2 * K if not mode else -(-100 // K) * K
    assert result["episodes"] == stopped and result["actors"]["restarts"] == 0
    assert_consistent(work / "out", "cut", stopped)


def test_a_resumed_actor_run_is_itself_reproducible(work):
    first = train("--seed", "4", "--actors", "2", "--episodes", "48", "--no-replays", "--out-dir", "a", "--name", "x")
    train("--seed", "4", "--actors", "2", "--episodes", "48", "--no-replays", "--out-dir", "b", "--name", "x")
    for d in ("a", "b"):
        train("--table", f"{d}/x.npz", "--force", "--episodes", "40", "--no-replays", "--out-dir", d)
    assert table_bytes("a/x.npz") == table_bytes("b/x.npz")
    assert (work / "a" / "x.episodes.csv").read_bytes() == (work / "b" / "x.episodes.csv").read_bytes()
    assert load_table(first["table"]).manifest["progress"]["episodes"] == 88


# --- a lost actor -----------------------------------------------------------------------------
class KillingActors(LocalActors):
    """Local actors, one of which is killed (SIGKILL) once: just before its ``at``-th
    request is sent (``when = "before"``) or just after (``"after"``: mid-play)."""

    def __init__(self, *args, victim: int = 1, at: int = 6, when: str = "after", **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.victim, self.at, self.when, self.sent = victim, at, when, 0

    def _kill(self) -> None:
        proc = self._procs[self.victim]
        os.kill(proc.pid, signal.SIGKILL)
        proc.join(10)

    def submit(self, i: int, request: bytes) -> None:
        hit = False
        if i == self.victim:
            self.sent += 1
            hit = self.sent == self.at
        if hit and self.when == "before":
            self._kill()
        super().submit(i, request)
        if hit and self.when == "after":
            self._kill()


def actor_run(
    agent: str, episodes: int, mode: str = "rounds", killer: dict | None = None, max_actions: int = 100
) -> tuple[str, int]:
    learn = LearnConfig(actors=2, actor_mode=mode, max_episodes=episodes, min_episodes=episodes)
    run = TrainingRun(make_env(SceneConfig(max_actions=max_actions)), RunState(learn, 3, agent))
    if killer is not None:
        run.host_actors(lambda specs, full: KillingActors(specs, full, **killer))
    summary = run.execute(episodes)
    assert summary.episodes == episodes
    return table_checksum(run.values), summary.actor_report["restarts"]


@pytest.fixture(scope="module")
def reference():
    """The checksum of a run none of whose actors is killed, made once per (agent, episodes,
    max_actions) for the module: the "before" and "after" kills are compared with the same run."""
    made: dict[tuple[str, int, int], str] = {}

    def of(agent: str, episodes: int, max_actions: int = 100) -> str:
        key = (agent, episodes, max_actions)
        if key not in made:
            checksum, restarts = actor_run(agent, episodes, max_actions=max_actions)
            assert restarts == 0
            made[key] = checksum
        return made[key]

    return of


@pytest.mark.parametrize("agent", ["qlearning", "sarsa", "double-q"])
@pytest.mark.parametrize("when", ["before", "after"])
def test_a_killed_actor_is_started_again_and_the_run_is_unchanged(agent, when, reference):
    episodes = 600
    expected = reference(agent, episodes)
    killed, restarts = actor_run(agent, episodes, killer={"at": 20, "when": when})
    assert restarts == 1
    assert killed == expected


@pytest.mark.parametrize("when", ["before", "after"])
def test_a_killed_sarsa_actor_whose_last_episode_was_cut_short_is_started_again_unchanged(when, reference):
    """Episodes of at most 5 actions (the optimum's length) are often truncated; SARSA
    defers a truncated episode's last update to the next episode's start. Actor 1's 9th
    request ended with one (episode 144), which its restarted self never played."""
    expected = reference("sarsa", 300, max_actions=5)
    killed, restarts = actor_run("sarsa", 300, killer={"at": 10, "when": when}, max_actions=5)
    assert restarts == 1 and killed == expected


def test_a_killed_actor_in_async_mode_is_started_again_and_the_run_finishes():
    checksum, restarts = actor_run("qlearning", 300, mode="async", killer={"at": 5, "when": "after"})
    assert restarts == 1 and len(checksum) == 64
