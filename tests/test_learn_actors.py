"""Parallel actors (``train --actors N``, ``[learn] actors``): one run played by N actor
processes, learnt by one learner. Written against the command line and the public API:
determinism in rounds, N = 1 as the serial run, the actor column of the CSV, replays,
async, the bad settings, Ape-X exploration and every learner that takes actors.

Ctrl-C, resume and lost actors are in test_learn_actors_faults.py (a second file, so
that xdist spreads the two over both cores).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from uarm_tui.learn.config import MAX_ACTORS, LearnConfig
from uarm_tui.learn.episode_log import ACTOR_CSV_HEADER, CSV_HEADER
from uarm_tui.learn.storage import load_table
from uarm_tui.replay.format import load_replay
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.factory import scene_from_mapping

from cli_helpers import cli

REPO = Path(__file__).parents[1]
K = 8  # [learn] publish_every's default: a round hands each actor K episodes


def train(*args: str) -> dict:
    """``uarm-tui train ARGS --json --no-replays``-less: the caller says about replays."""
    rc, out, err = cli("train", "--json", *args)
    assert rc == 0, err
    return json.loads(out)


def table_bytes(path: Path | str) -> dict[str, bytes]:
    """Every member of a saved table, byte for byte, but the manifest's ``created`` stamp
    (the one thing two runs of the same seed may not share)."""
    with np.load(path, allow_pickle=False) as z:
        members = {name: z[name].tobytes() for name in z.files}
    manifest = json.loads(members.pop("manifest"))
    manifest.pop("created")
    members["manifest"] = json.dumps(manifest, sort_keys=True).encode()
    return members


def rows(csv: Path | str) -> list[list[str]]:
    return [line.split(",") for line in Path(csv).read_text().splitlines()[1:]]


def round_actor(episode: int, n: int, k: int = K, first: int = 1) -> int:
    """Rounds: episodes first.. are handed out k to actor 0, the next k to actor 1, ..."""
    return ((episode - first) // k) % n


# --- 1. determinism in rounds, and N matters -----------------------------------------------
def test_rounds_give_byte_identical_runs_for_a_seed_and_n_changes_the_run(work):
    csvs = {}
    for n in (1, 2, 3):
        a = train("--seed", "3", "--actors", str(n), "--episodes", "300", "--no-replays", "--out-dir", "a", "--name", f"n{n}")
        b = train("--seed", "3", "--actors", str(n), "--episodes", "300", "--no-replays", "--out-dir", "b", "--name", f"n{n}")
        assert a["episodes"] == b["episodes"] == 300
        assert table_bytes(a["table"]) == table_bytes(b["table"])
        assert Path(a["csv"]).read_bytes() == Path(b["csv"]).read_bytes()
        assert a["visited_states"] == b["visited_states"]
        csvs[n] = rows(a["csv"])
        assert ("actors" in a) == (n > 1)
        if n > 1:
            assert a["actors"]["actors"] == n and a["actors"]["applied"] == [sum(1 for r in csvs[n] if r[-1] == str(i)) for i in range(n)]
    # the actors' episodes are not the serial run's: an N that was ignored would give the same rows
    played = {n: [r[:7] for r in csvs[n]] for n in csvs}
    assert played[1] != played[2] != played[3] != played[1]
    assert {r[-1] for r in csvs[2]} == {"0", "1"} and {r[-1] for r in csvs[3]} == {"0", "1", "2"}
    assert len(csvs[1][0]) == 7  # the serial CSV has no actor column


# --- 2. N = 1 is today's serial run, byte for byte ----------------------------------------
def test_one_actor_is_the_shipped_serial_run(work):
    result = train("--actors", "1", "--seed", "0", "--no-replays", "--out-dir", "out", "--name", "default")
    assert "actors" not in result
    shipped = REPO / "saved_tables"
    assert Path(result["csv"]).read_bytes() == (shipped / "default.episodes.csv").read_bytes()
    assert table_bytes(result["table"]) == table_bytes(shipped / "default.npz")


# --- 4. bad settings: one line, exit 2 ----------------------------------------------------
@pytest.mark.parametrize(
    "args, config, words",
    [
        (["--actors", "0"], None, ["--actors", "[1, 64]", "0"]),
        (["--actors", str(MAX_ACTORS + 1)], None, ["--actors", "[1, 64]", "65"]),
        (["--actors", "two"], None, ["--actors", "integer"]),
        (["--publish-every", "0"], None, ["--publish-every", "0"]),
        ([], "[learn]\nactors = 0\n", ["bad.toml", "learn.actors", "0"]),
        ([], '[learn]\nactors = "two"\n', ["bad.toml", "learn.actors", "'two'"]),
        ([], "[learn]\nactors = 65\n", ["bad.toml", "learn.actors", "65"]),
        ([], '[learn]\nactor_mode = "fast"\n', ["bad.toml", "learn.actor_mode", "'fast'"]),
        ([], '[learn]\nactor_epsilon = "each"\n', ["bad.toml", "learn.actor_epsilon", "'each'"]),
        ([], "[learn]\npublish_every = 0\n", ["bad.toml", "learn.publish_every", "0"]),
        (["--ray"], None, ["--ray", "--actors 2"]),
        (["--ray", "--actors", "1"], None, ["--ray", "--actors 2"]),
        (["--actors", "2", "--agent", "dyna-q"], None, ["dyna-q", "exploration_bonus = 0"]),
        (["--actors", "2", "--agent", "prioritized-sweeping"], None, ["prioritized-sweeping", "exploration_bonus = 0"]),
        (["--actors", "2", "--agent", "qlearning", "--exploration-bonus", "1"], None, ["qlearning", "exploration_bonus = 0"]),
    ],
)
def test_bad_actor_settings_are_refused_in_one_line(work, args, config, words):
    if config is not None:
        (work / "bad.toml").write_text(config)
        args = ["--config", "bad.toml", *args]
    rc, out, err = cli("train", "--episodes", "5", "--no-replays", "--out-dir", "out", *args)
    assert rc == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)
    assert not list((work / "out").iterdir())  # nothing written


# --- 5. the CSV's actor column ------------------------------------------------------------
def test_the_actor_column_follows_the_rounds(work):
    n, k = 3, 5
    result = train("--seed", "1", "--actors", str(n), "--publish-every", str(k), "--episodes", "100", "--no-replays", "--out-dir", "out")
    csv = Path(result["csv"])
    assert csv.read_text().startswith(ACTOR_CSV_HEADER)
    got = rows(csv)
    assert [int(r[0]) for r in got] == list(range(1, 101))
    assert [int(r[-1]) for r in got] == [round_actor(e, n, k) for e in range(1, 101)]
    assert result["actors"]["applied"] == [sum(1 for e in range(1, 101) if round_actor(e, n, k) == i) for i in range(n)]


def test_a_resumed_csv_keeps_its_header_whatever_the_actors(work):
    serial = train("--seed", "2", "--episodes", "30", "--no-replays", "--out-dir", "out", "--name", "s")
    train("--table", serial["table"], "--force", "--actors", "2", "--episodes", "32", "--no-replays", "--out-dir", "out")
    text = Path(serial["csv"]).read_text()
    assert text.startswith(CSV_HEADER) and not text.startswith(ACTOR_CSV_HEADER)
    assert [len(r) for r in rows(serial["csv"])] == [7] * 62
    assert load_table(serial["table"]).manifest["progress"]["episodes"] == 62

    parallel = train("--seed", "2", "--actors", "2", "--episodes", "32", "--no-replays", "--out-dir", "out", "--name", "p")
    train("--table", parallel["table"], "--force", "--actors", "1", "--episodes", "10", "--no-replays", "--out-dir", "out")
    got = rows(parallel["csv"])
    assert Path(parallel["csv"]).read_text().startswith(ACTOR_CSV_HEADER)
    assert [r[-1] for r in got] == [str(round_actor(e, 2)) for e in range(1, 33)] + [""] * 10  # the learner's own: no actor


@pytest.mark.parametrize("actor", ["x", "-1", "1.5", "1234", str(MAX_ACTORS)])
def test_a_damaged_actor_field_is_refused_on_resume(work, actor):
    result = train("--seed", "2", "--actors", "2", "--episodes", "16", "--no-replays", "--out-dir", "out")
    csv = Path(result["csv"])
    lines = csv.read_text().splitlines(keepends=True)
    lines[5] = lines[5].rsplit(",", 1)[0] + f",{actor}\n"
    csv.write_text("".join(lines))
    before = csv.read_bytes()
    rc, out, err = cli("train", "--table", result["table"], "--force", "--episodes", "4", "--no-replays", "--out-dir", "out")
    assert rc == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "line 6" in err and "actor" in err and csv.name in err
    assert csv.read_bytes() == before


# --- 6. replays record the actor, and verify ----------------------------------------------
@pytest.mark.parametrize("mode", [[], ["--async"]])
def test_replays_of_an_actor_run_name_the_actor_and_verify(work, mode):
    result = train(
        "--seed", "5", "--actors", "2", *mode, "--episodes", "40", "--record-every", "10", "--out-dir", "out",
        "--replays-dir", "r",
    )
    by_episode = {int(r[0]): r for r in rows(result["csv"])}
    replays = [json.loads(Path(p).read_text().splitlines()[0]) for p in result["replays"]]
    assert [h["tag"] for h in replays] == ["every"] * 4 + ["test"]
    assert "actor" not in replays[-1]  # the greedy test: the learner's own episode
    for path, header in zip(result["replays"], replays):
        rc, out, err = cli("replay", path, "--verify")
        assert rc == 0, out + err
        if header["tag"] == "test":
            continue
        assert header["actor"] == int(by_episode[header["episode"]][-1])
        assert load_replay(path).header["actor"] == header["actor"]
        if mode:  # async episodes are played from the actor's own generator: the replay says which
            assert header["rng"].startswith(f"uarm-tui:5:actor{header['actor']}:")
        else:  # rounds: the episode's own generator, as in a serial run
            assert header["rng"] == f"uarm-tui:5:{header['episode']}"
            assert header["actor"] == round_actor(header["episode"], 2)


# --- 7. async --------------------------------------------------------------------------------
def test_async_runs_to_the_stopping_rule_with_valid_files(work):
    result = train("--seed", "0", "--actors", "2", "--async", "--no-replays", "--out-dir", "out")
    assert result["stop_reason"] == "stopping_rule" and result["stopped_by_rule"]
    loaded = load_table(result["table"])
    assert loaded.manifest["progress"]["episodes"] == result["episodes"]
    assert loaded.manifest["learn"]["actor_mode"] == "async" and loaded.manifest["learn"]["actors"] == 2
    csv = Path(result["csv"])
    assert loaded.csv_sha256 == hashlib.sha256(csv.read_bytes()).hexdigest()
    got = rows(csv)
    assert [int(r[0]) for r in got] == list(range(1, result["episodes"] + 1))  # numbered in the learner's order
    assert {r[-1] for r in got} == {"0", "1"}
    assert sum(r[1] == "1" for r in got) == result["successes"]
    assert result["actors"]["applied"] == [sum(r[-1] == str(i) for r in got) for i in range(2)]
    assert result["test"]["success"]


# --- 8. transitions one env simulated, another takes ----------------------------------------
TINY = {"step": 0.04, "y_range": [-0.12, -0.04], "z_range": [0.0, 0.12], "start": [-0.28, -0.08, 0.12],
        "object": {"x": -0.28, "y": -0.08}}


def reachable_pairs(env: PickPlaceEnv, depth: int) -> list[tuple[int, int]]:
    """Every (observation, action) pair within ``depth`` moves of the start (breadth first)."""
    seen, frontier, pairs = {env.start_obs}, [env.start_obs], []
    for _ in range(depth):
        nxt = []
        for obs in frontier:
            for a in range(env.action_space.n):
                pairs.append((obs, a))
                t = env.transition(obs, a)
                if not t.terminated and t.obs not in seen:
                    seen.add(t.obs)
                    nxt.append(t.obs)
        frontier = nxt
    return pairs


def outcome(t) -> tuple:
    return (t.state, t.obs, t.reward, t.rule, t.path, t.object, t.bin, t.terminated, t.success, repr(t.info))


@pytest.mark.parametrize("scene, depth", [(TINY, 100), ({}, 2)], ids=["tiny-all", "default-2-moves"])
def test_shared_transitions_are_the_simulated_ones_and_cost_no_physics(scene, depth):
    config = scene_from_mapping(scene)
    source = PickPlaceEnv(config)
    source.share_simulated()
    pairs = reachable_pairs(source, depth)
    entries = source.take_simulated()
    assert len(entries) == source.simulated_count > 0 and source.take_simulated() == []
    if depth == 100:
        assert len(pairs) == source.simulated_count  # every reachable pair, each simulated once
    taker = PickPlaceEnv(config)
    assert taker.add_simulated(entries) == len(entries)
    assert taker.add_simulated(entries) == 0  # nothing new the second time
    reference = PickPlaceEnv(config)  # simulates everything itself
    for obs, a in pairs:
        assert outcome(taker.transition(obs, a)) == outcome(reference.transition(obs, a)), (obs, a)
    assert taker.simulated_count == 0 and reference.simulated_count == len(entries)
    # stepping an episode through the taken transitions is the reference's episode too
    for env in (taker, reference):
        env.reset(seed=0)
    for a in (pairs[0][1], pairs[1][1]):
        assert repr(taker.step(a)) == repr(reference.step(a))
    assert taker.simulated_count == 0


# --- 9. Ape-X exploration ------------------------------------------------------------------
def test_ape_x_epsilon_is_horgans_spread():
    for n in (2, 3, 5, MAX_ACTORS):
        learn = LearnConfig(actors=n, actor_epsilon="ape-x")
        shared = LearnConfig(actors=n)
        for episode in (1, 500, 2000):
            eps = LearnConfig().epsilon_for(episode)
            for i in (0, 1, n // 2, n - 1):
                assert math.isclose(learn.actor_epsilon_for(episode, i), eps ** (1 + 7 * i / (n - 1)), rel_tol=1e-12)
                assert shared.actor_epsilon_for(episode, i) == eps
        assert learn.actor_epsilon_for(1, 0) == LearnConfig().epsilon_for(1)  # actor 0 explores at the schedule's rate
    assert LearnConfig(actors=1, actor_epsilon="ape-x").actor_epsilon_for(7, 0) == LearnConfig().epsilon_for(7)


def test_ape_x_epsilon_shows_in_each_actors_csv_rows(work):
    n = 3
    serial = rows(train("--seed", "6", "--episodes", "48", "--no-replays", "--out-dir", "out", "--name", "s")["csv"])
    apex = rows(train("--seed", "6", "--actors", str(n), "--actor-epsilon", "ape-x", "--episodes", "48", "--no-replays",
                      "--out-dir", "out", "--name", "a")["csv"])
    for s, a in zip(serial, apex, strict=True):
        i = int(a[-1])
        assert i == round_actor(int(a[0]), n)
        assert a[5] == f"{float(s[5]) ** (1 + 7 * i / (n - 1)):.12g}"  # the schedule's epsilon, spread by actor
    assert len({a[5] for a in apex[:3 * K]}) > 1


# --- 10. every learner that takes actors, deterministically ---------------------------------
NETWORK = {"hidden_units": 8, "batch_size": 4, "learning_starts": 8, "replay_size": 200}  # tiny: a test, not a study
FEATURES = '[scene]\nobservation = "features"\n\n[learn.network]\n' + "".join(f"{k} = {v}\n" for k, v in NETWORK.items())


NO_BONUS = "[learn]\nexploration_bonus = 0\nplanning_steps = 3\n"
LEARNERS = [
    ("qlearning", None), ("sarsa", None), ("expected-sarsa", None), ("double-q", None), ("random", None),
    ("dyna-q", NO_BONUS), ("prioritized-sweeping", NO_BONUS), ("linear-q", FEATURES), ("dqn", FEATURES),
]


@pytest.mark.parametrize("agent, config", LEARNERS, ids=[a for a, _ in LEARNERS])
def test_every_learner_with_actors_is_deterministic(work, agent, config):
    if agent == "dqn":
        pytest.importorskip("torch")
    extra = []
    if config is not None:
        (work / "c.toml").write_text(config)
        extra = ["--config", "c.toml"]
    episodes = "24" if agent in ("linear-q", "dqn") else "40"
    runs = [train(*extra, "--agent", agent, "--seed", "2", "--actors", "2", "--publish-every", "4", "--episodes", episodes,
                  "--no-replays", "--out-dir", d) for d in ("a", "b")]
    a, b = runs
    assert a["agent"] == agent and a["episodes"] == int(episodes)
    assert table_bytes(a["table"]) == table_bytes(b["table"])
    assert Path(a["csv"]).read_bytes() == Path(b["csv"]).read_bytes()
    assert [r[-1] for r in rows(a["csv"])] == [str(round_actor(e, 2, 4)) for e in range(1, int(episodes) + 1)]
