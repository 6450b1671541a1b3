"""A mistyped flag, command or choice gets the closest one suggested, in one line, exit 2 (issue 20)."""

from __future__ import annotations

import pytest
from cli_helpers import cli


@pytest.mark.parametrize(
    "argv, suggestion",
    [
        (["train", "--sed", "0"], "uarm-tui train: error: unknown flag --sed; did you mean --seed?"),
        (["train", "--episodes=3", "--seeed=1"], "unknown flag --seeed; did you mean --seed?"),
        (["test", "--tabel", "x.npz"], "unknown flag --tabel; did you mean --table?"),
        (["replay", "--pritn", "x.jsonl"], "unknown flag --pritn; did you mean --print?"),
        (["tarin"], "invalid choice: 'tarin'"),
        (["train", "--agent", "sarsaa"], "did you mean sarsa?"),
    ],
)
def test_a_typo_gets_the_closest_name_in_one_line(argv, suggestion):
    rc, out, err = cli(*argv)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert suggestion in err, err


def test_the_command_typo_names_the_command():
    assert "did you mean train?" in cli("tarin")[2]


def test_nothing_close_still_says_what_was_not_understood():
    rc, out, err = cli("train", "--zzzz")
    assert rc == 2 and err.count("\n") == 1 and "unknown flag --zzzz" in err and "did you mean" not in err
    rc, out, err = cli("solve", "stray")
    assert rc == 2 and "unexpected argument: stray" in err
