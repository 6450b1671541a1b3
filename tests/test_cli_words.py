"""What the CLI says a learner is: no text calls every learner a Q-table (issue 30).

The learners are Q-tables, a linear function and a network: the top-level help
names both kinds, the dashboard's help its learned values, and ``replay --print``
labels the recorded checksum as the values' (a table's or a network's), not a table's."""

from __future__ import annotations

import json
from pathlib import Path

from uarm_tui.cli import build_parser, main

REPO = Path(__file__).resolve().parents[1]


def _help(*argv: str) -> str:
    parser = build_parser()
    if not argv:
        return parser.format_help()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices[argv[0]].format_help() + " ".join(h.help or "" for h in sub._choices_actions if h.dest == argv[0])


def test_the_top_level_help_names_networks_too():
    text = " ".join(_help().split())
    assert "tabular Q-learning" not in text
    assert "Q-table" in text and "network" in text


def test_the_dashboards_help_reads_learned_values_not_a_q_table():
    text = " ".join(_help("tui").split())
    assert "Q-table" not in text and "learned values" in text


def test_replay_print_labels_the_checksum_as_the_values(capsys):
    replay = REPO / "replays" / "default-test.jsonl"
    checksum = json.loads(replay.read_text().splitlines()[0])["table_checksum"]
    assert main(["replay", str(replay), "--print", "--width", "200"]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if checksum in line)
    assert " values " in f" {row} " and " table " not in f" {row} ", row
