"""The replay shipped in replays/: valid, optimal, made by the shipped table, printable, listed."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from uarm_tui.cli import main
from uarm_tui.learn.agents import make_agent
from uarm_tui.learn.episode import run_episode
from uarm_tui.learn.solver import solve
from uarm_tui.replay.format import load_replay
from uarm_tui.sim.env import PickPlaceEnv

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "replays" / "default-test.jsonl"
TABLES = (ROOT / "saved_tables" / "default.npz", ROOT / "uarm_tui" / "data" / "default.npz")


def test_shipped_replay_verifies(capsys) -> None:
    assert main(["replay", str(SHIPPED), "--verify"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{SHIPPED}: OK: all ")


def test_shipped_replay_is_optimal() -> None:
    replay = load_replay(SHIPPED)
    optimum = solve(PickPlaceEnv(replay.scene))
    assert replay.outcome["success"]
    assert replay.outcome["actions"] == optimum.least_actions
    assert replay.outcome["return"] == optimum.best_return
    assert replay.header["greedy"] and replay.outcome["explorations"] == 0


def test_shipped_replay_comes_from_the_shipped_table() -> None:
    from uarm_tui.learn.storage import load_table, table_checksum

    table_path = next((p for p in TABLES if p.exists()), None)
    if table_path is None:
        pytest.skip("no shipped table yet (saved_tables/default.npz)")
    loaded = load_table(table_path)
    replay = load_replay(SHIPPED)
    assert replay.header["table_checksum"] == table_checksum(loaded.values)
    assert replay.header["scene_digest"] == loaded.scene.digest()
    env = PickPlaceEnv(loaded.scene)
    agent = make_agent("qlearning", loaded.values, loaded.learn)
    again = run_episode(env, agent, 0, 0.0, random.Random(0), learn=False, greedy=True, record=True)
    assert again.steps == replay.steps


def test_print_of_the_shipped_replay(capsys) -> None:
    assert main(["replay", str(SHIPPED), "--print"]) == 0
    out = capsys.readouterr().out
    lines = [json.loads(x) for x in SHIPPED.read_text().splitlines()]
    header, steps = lines[0], lines[1:]
    o = header["outcome"]
    assert "success" in out and f"return {o['return']:+g}, {o['actions']} actions" in out
    assert f"greedy test after {header['episode']:,} training episodes" in out
    assert header["table_checksum"] in out and header["scene_digest"] in out
    body = out[out.index("steps") :]
    positions = [body.index(s["label"], body.index(f" {s['index']} ")) for s in steps]
    assert positions == sorted(positions)  # the steps appear in order, each with its label
    for s in steps:
        assert f"{s['reward']:+g}" in body and f"{s['rule']} {s['rule_name'].replace('_', ' ')}" in body
    assert "final state, after step" in out and "top view" in out


def test_list_shows_the_shipped_replay(capsys) -> None:
    assert main(["replay", "--list", str(SHIPPED.parent), "--width", "160"]) == 0
    out = capsys.readouterr().out
    row = next(ln for ln in out.splitlines() if SHIPPED.name in ln)
    h = json.loads(SHIPPED.read_text().splitlines()[0])
    assert "success" in row and f"{h['outcome']['return']:+g}" in row and f"{h['episode']:,}" in row
    assert "invalid:" not in out
