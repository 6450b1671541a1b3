"""A loaded table's history for the charts, read from its episode CSV.

``train`` (and a dashboard save) write ``NAME.episodes.csv`` next to
``NAME.npz``; when the dashboard opens a table, its charts, strip and rolling
success rate continue from those rows instead of starting empty. The rows are
read through :func:`uarm_tui.learn.episode_log.copy_csv_rows`, which validates
every column and stops at the table's episode count, and are folded into a
bounded :class:`EpisodeHistory` as they stream, so a long run's CSV costs
time but not memory. No CSV (a table saved by an older dashboard, a copy
without it) is no history; a damaged one is reported and skipped: the table
itself is still fine.
"""

from __future__ import annotations

from pathlib import Path

from uarm_tui.errors import UarmError
from uarm_tui.learn.episode_log import copy_csv_rows, csv_path
from uarm_tui.sim.interface import RULE_BY_NUMBER
from uarm_tui.ui.models.history import EpisodeHistory, EpisodeSummary


def summary_of_row(line: str) -> EpisodeSummary:
    """One validated CSV row (``episode,success,reward,actions,explorations,epsilon,rule``,
    then ``actor`` in a run with parallel actors).

    The CSV has no "truncated" column: an episode that ended without a rule that
    ends episodes ran out of actions."""
    episode, success, reward, actions, explorations, epsilon, rule, *rest = line.rstrip("\n").split(",")
    actor = int(rest[0]) if rest and rest[0] else None
    rule_number = int(rule)
    known = RULE_BY_NUMBER.get(rule_number)
    truncated = success == "0" and not (known is not None and known.ends)
    return EpisodeSummary(int(episode), success == "1", int(explorations), float(reward), int(actions), float(epsilon), rule_number, truncated, actor)


def read_history(table_path: Path, episodes: int, window: int, rolling: int) -> tuple[EpisodeHistory, str]:
    """The history of the table at ``table_path`` (its first ``episodes`` rows) and
    a few words about where it came from (for the notification)."""
    history = EpisodeHistory(window, rolling)
    path = csv_path(Path(table_path))
    if episodes == 0:
        return history, ""
    if not path.is_file():
        return history, f"no {path.name}: charts start empty"
    try:
        copy_csv_rows(path, episodes, lambda line: history.add(summary_of_row(line)))
    except UarmError as exc:
        return EpisodeHistory(window, rolling), f"history not shown: {exc}"
    return history, f"history from {path.name}"
