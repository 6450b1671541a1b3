"""Headless output at 80 columns: no line wider, nothing cut with an ellipsis, every word,
path and number whole (uarm_tui/width.py). The commands run as a user runs them, in a
subprocess with COLUMNS=80; the table's figures are checked against the results rows."""

from __future__ import annotations

import json
import math
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

from cli_helpers import cli
from uarm_tui.sweep.engine import run_sweep
from uarm_tui.sweep.executors import SerialExecutor
from uarm_tui.sweep.plan import expand
from uarm_tui.sweep.results import ResultsFile, load_rows, summary_columns
from uarm_tui.sweep.worker import guarded
from uarm_tui.width import wrap

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "replays" / "default-test.jsonl"
WIDTH = 80
AGENTS = ("prioritized-sweeping", "expected-sarsa")  # long names: the wide table needs more than 80 columns


def run80(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, COLUMNS=str(WIDTH), PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "uarm_tui", *args], cwd=cwd, env=env, capture_output=True, text=True)


def assert_fits(text: str) -> None:
    for line in text.splitlines():
        assert len(line) <= WIDTH, line
        assert "…" not in line, line  # rich's mark of a cut cell


def words(text: str) -> list[str]:
    return text.split()


def unfold(folded: str) -> list[str]:
    """The words of a folded message, its lines joined back with a space after each line but
    one that ends in a slash: the words of the message itself if every break was at a space
    or right after a slash."""
    return "".join(line.strip() + ("" if line.endswith("/") else " ") for line in folded.split("\n")).split()


# --- folding a message ---------------------------------------------------------------------
MESSAGE = ("uarm-tui: error: saved_tables/a-rather-long-name-for-a-run.npz: already exists (pass --force "
           "to overwrite it, or choose another --name); known keys: actor_epsilon, actor_mode, actors, "
           "discount, epsilon, epsilon_decay, exploration_bonus, 1,234,567 episodes")


@pytest.mark.parametrize("width", [40, 50, 80])
def test_a_message_folds_at_spaces_and_keeps_every_word(width):
    out = wrap(MESSAGE, width)
    lines = out.split("\n")
    assert len(lines) > 1 and all(len(line) <= width for line in lines)
    assert unfold(out) == words(MESSAGE)  # nothing lost, nothing cut
    assert all(line.startswith("  ") for line in lines[1:])  # continuation lines are indented


def test_a_path_longer_than_a_line_breaks_only_after_a_slash():
    path = "some/deeper/directory/for/the/tables/a-rather-long-name-for-this-run.episodes.csv"
    out = wrap(f"wrote {path} and more", 50)
    lines = out.split("\n")
    assert len(lines) > 1 and all(len(line) <= 50 for line in lines)
    assert unfold(out) == ["wrote", path, "and", "more"]
    assert any(line.endswith("/") for line in lines)


def test_a_word_longer_than_the_width_stays_whole():
    word = "x" * 30
    assert wrap(f"a {word} b", 26).split("\n") == ["a", f"  {word}", "  b"]


def test_without_a_width_a_message_stays_one_line():
    assert wrap(MESSAGE, None) == MESSAGE
    rc, out, err = cli("test", "--table", "x" * 120 + ".npz")  # in-process: a StringIO, no COLUMNS
    assert rc == 2 and err.count("\n") == 1


# --- the commands at 80 columns --------------------------------------------------------------
def big_summary(run):
    """Figures in the thousands (thousands separators in the table), some runs never optimal."""
    values = {name: None for name in summary_columns()}
    k = AGENTS.index(run.agent)
    first = None if run.seed == 3 else 1_000 + 517 * run.seed + 211 * k
    values.update(
        episodes=2_500 + 731 * run.seed, successes=run.seed, steps=10_000 + run.seed, first_success=900 + 13 * run.seed,
        first_optimal=first, stop_reason="stopping_rule" if first else "max_episodes", stopped_by_rule=first is not None,
        greedy_success=True, greedy_actions=5, greedy_return=12.0, greedy_optimal=first is not None, least_actions=5,
        best_return=12.0, visited_states=184, table_checksum=f"{run.key}", wall_time=1.25 + 0.5 * run.seed + k,
    )
    return values, None


def big_task(run):
    return guarded(run, big_summary)


class Flag:
    pressed = False


@pytest.fixture
def results(tmp_path):
    runs = expand({"sweep": {"agents": list(AGENTS), "seeds": "0-5"}, "learn": {"epsilon": [0.1, 0.3]}}).runs
    path = tmp_path / "results.csv"
    run_sweep(runs, ResultsFile(path), SerialExecutor(big_task), Flag())
    return path


def shown(v: float, figure: str) -> str:
    """A number as the table shows it, computed here from the rows."""
    if math.isinf(v):
        return "never"
    if figure == "wall_time":
        return f"{v:,.2f}"
    return f"{v:,.0f}" if float(v).is_integer() else f"{v:,.1f}"


def test_the_sweep_report_at_80_columns_stacks_its_groups_and_cuts_no_number(results, tmp_path):
    p = run80("sweep", "--report", str(results), "--by", "agent,epsilon", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert_fits(p.stdout)
    assert "..." not in p.stdout
    rc, out, err = cli("sweep", "--report", str(results), "--by", "agent,epsilon", "--json")
    intervals = {(g["group"]["agent"], g["group"]["epsilon"]): g["figures"] for g in json.loads(out)["groups"]}
    rows = load_rows(results)
    blocks = re.split(r"\n(?=agent )", p.stdout)[1:]
    assert len(blocks) == 4
    for block in blocks:
        m = re.match(r"agent (\S+), epsilon (\S+): runs (\d+), optimal (\d+)/(\d+), rule (\d+)/(\d+)", block)
        assert m, block
        agent, eps = m[1], float(m[2])
        mine = [r for r in rows if r["agent"] == agent and r["epsilon"] == eps]
        reached = [r for r in mine if r["first_optimal"] is not None]
        assert (int(m[3]), int(m[4]), int(m[5])) == (len(mine), len(reached), len(mine))
        assert (int(m[6]), int(m[7])) == (sum(r["stopped_by_rule"] for r in mine), len(mine))
        for label, figure, values in (
            ("first success", "first_success", [r["first_success"] for r in mine]),
            ("first optimal", "first_optimal", [math.inf if r["first_optimal"] is None else r["first_optimal"] for r in mine]),
            ("stop rule", "rule_episodes", [r["episodes"] if r["stopped_by_rule"] else math.inf for r in mine]),
            ("wall s", "wall_time", [r["wall_time"] for r in mine]),
        ):
            line = next(x for x in block.splitlines() if x.startswith(f"│ {label} "))
            cells = [c.strip() for c in line.strip("│").split("│")]
            est = intervals[(agent, eps)][figure]
            low, high = (math.inf if est[k] == "never" else est[k] for k in ("ci_low", "ci_high"))
            assert cells == [label, f"{sum(math.isfinite(v) for v in values)}/{len(values)}",
                             shown(statistics.median(values), figure), f"[{shown(low, figure)}, {shown(high, figure)}]"]


def test_compare_at_80_columns_fits_and_counts_every_run(tmp_path):
    config = tmp_path / "short.toml"
    config.write_text("[learn]\nmax_episodes = 30\nmin_episodes = 10\n")
    env = dict(os.environ, COLUMNS=str(WIDTH), PYTHONPATH=str(ROOT))
    no_plots = ("import sys; sys.modules['matplotlib'] = None\n"  # no figures to draw (seconds); its note instead
                "from uarm_tui.cli import main; sys.exit(main(sys.argv[1:]))")
    p = subprocess.run([sys.executable, "-c", no_plots, "compare", "--agents", ",".join(AGENTS), "--seeds", "0-1",
                        "--config", str(config), "--out", "race", "--workers", "1", "--quiet"],
                       cwd=tmp_path, env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert_fits(p.stdout + p.stderr)
    assert "..." not in p.stdout and "(in a checkout: pip install '.[plot]')" in " ".join(p.stdout.split())
    rows = load_rows(tmp_path / "race" / "compare.csv")
    for agent in AGENTS:
        mine = [r for r in rows if r["agent"] == agent]
        line = next(x for x in p.stdout.splitlines() if x.startswith(f"agent {agent}:"))
        assert line == (f"agent {agent}: runs {len(mine)}, optimal {sum(r['first_optimal'] is not None for r in mine)}/2, "
                        f"rule {sum(r['stopped_by_rule'] for r in mine)}/2")
        block = p.stdout.split(line, 1)[1]
        wall = next(x for x in block.splitlines() if x.startswith("│ wall s "))
        assert shown(statistics.median(r["wall_time"] for r in mine), "wall_time") in wall


@pytest.mark.parametrize("args", [
    ("robot", str(SHIPPED)),  # the listing: 127 columns side by side
    ("robot", str(SHIPPED), "--gcode"),  # its lift notes on stderr
    ("test", "--table", "saved_tables/a-table-with-a-rather-long-name-that-is-not-there-at-all.npz"),
    ("train", "--config", "bad.toml"),  # the unknown key with every known one
    ("solve",),
    ("replay", str(SHIPPED), "--verify"),
])
def test_commands_at_80_columns_fit_and_keep_every_word(args, tmp_path):
    (tmp_path / "bad.toml").write_text("[learn]\nepsilno = 0.1\n")
    p = run80(*args, cwd=tmp_path)
    assert p.returncode in (0, 2), p.stderr
    assert_fits(p.stdout + p.stderr)
    wide = subprocess.run([sys.executable, "-m", "uarm_tui", *args], cwd=tmp_path, capture_output=True, text=True,
                          env={k: v for k, v in os.environ.items() if k != "COLUMNS"} | {"PYTHONPATH": str(ROOT)})
    if args == ("robot", str(SHIPPED)):  # the folded listing moves the frames to a line of their own
        assert all(w in p.stdout for w in words(wide.stdout))
        gcode = run80("robot", str(SHIPPED), "--gcode", cwd=tmp_path).stdout.splitlines()
        commands = [g for g in gcode if not g.startswith(";")]  # the comment lines at the top are --gcode's own
        assert commands and all(any(g in line for line in p.stdout.splitlines()) for g in commands)
    else:  # the rest only folds: the same words, in the same order (timings aside)
        def same(folded: str, plain: str) -> bool:
            timing = re.compile(r"\d+\.\d+ s\b")
            return unfold(timing.sub("T s", folded)) == words(timing.sub("T s", plain))

        assert same(p.stdout, wide.stdout) and same(p.stderr, wide.stderr)


def test_train_summary_at_80_columns_breaks_a_long_path_after_a_slash(tmp_path):
    out_dir = "some/deeper/directory/for/the/tables"
    name = "a-rather-long-name-for-this-run"
    p = run80("train", "--seed", "0", "--name", name, "--out-dir", out_dir, "--no-replays", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert_fits(p.stdout + p.stderr)
    cells = [line.split("│")[2].strip() for line in p.stdout.splitlines() if line.count("│") == 3]
    joined = unfold("\n".join(cells))
    for path in (f"{out_dir}/{name}.npz", f"{out_dir}/{name}.episodes.csv", f"{out_dir}/{name}.log"):
        assert path in joined and (tmp_path / path).is_file()


def test_every_help_at_80_columns_fits_and_breaks_no_name_at_a_hyphen(tmp_path):
    """argparse's own folding breaks at hyphens (``prioritized-`` / ``sweeping``); ours only at spaces."""
    from uarm_tui.cli import COMMANDS
    from uarm_tui.learn.agents import learner_names

    code = ("import contextlib, io, sys\nfrom uarm_tui.cli import main\n"
            "for c in [[], *[[x] for x in sys.argv[1:]]]:\n"
            "    with contextlib.suppress(SystemExit):\n        main([*c, '--help'])\n    print('=' * 3)\n")
    env = dict(os.environ, COLUMNS=str(WIDTH), PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-c", code, *COMMANDS], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.count("===") == len(COMMANDS) + 1, p.stderr
    assert_fits(p.stdout)
    for line in p.stdout.splitlines():
        assert not re.search(r"\w-$", line), line  # a word cut at its hyphen
    assert "prioritized-sweeping" in p.stdout and all(a in p.stdout for a in learner_names())
