"""The live status lines of ``train``, ``solve`` and ``sweep`` (uarm_tui.progress),
read back as rendered at a terminal's width (issue 20: at 80 columns rich's
columns cut the ETA to ``ETA `` and the count to ``936…``)."""

from __future__ import annotations

import io
import re

import pytest
from rich.console import Console

from uarm_tui.progress import Field, Status, fit_line

ETA = re.compile(r"ETA (\d+(\.\d)? s|\d+ min \d\d s|[\d,]+ h \d\d min)")


def rendered(renderable, width: int) -> str:
    console = Console(file=io.StringIO(), width=width, color_system=None)
    console.print(renderable)
    return console.file.getvalue().rstrip("\n")


@pytest.fixture(scope="module")
def train_bar():
    """A train status line 1,185 episodes into a 10,000-episode cap."""
    from uarm_tui.commands.train_output import ProgressBar
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import PickPlaceEnv

    run = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(max_episodes=10_000, min_episodes=0), 0))
    bar = ProgressBar(True, run, None, console=Console(file=io.StringIO(), width=80))
    with bar:
        run.observe(bar)
        for _ in range(1185):
            run.run_one()
    return bar


@pytest.mark.parametrize("width", [80, 100, 140])
def test_the_train_line_shows_done_of_total_a_bar_and_a_readable_eta(train_bar, width):
    line = rendered(train_bar.line.renderable(), width)
    assert "\n" not in line and len(line) <= width
    assert "episode 1,185/10,000 " in line  # thousands separators, never cut
    assert "━" in line  # the bar
    assert ETA.search(line), line  # a value after ETA
    assert "…" not in line


def test_a_wider_line_keeps_more_fields(train_bar):
    narrow, wide = rendered(train_bar.line.renderable(), 80), rendered(train_bar.line.renderable(), 140)
    assert "steps/s" in wide and "eps " in wide and "taken" in wide
    assert len(wide.split()) > len(narrow.split())


def test_the_bar_is_the_last_to_go_before_the_essentials():
    status = Status(5, 10, [Field("5/10", 100), Field("minor", 1), Field("ETA 3 s", 90)], bar_priority=50)
    texts = ["".join(t for t, _ in fit_line(status, w)) for w in (40, 22, 12)]
    assert "minor" in texts[0] and "━" in texts[0]
    assert "minor" not in texts[1] and "━" in texts[1]
    assert texts[2] == "5/10 ETA 3 s"


def test_the_solver_line_of_a_fixed_scene_has_no_layout_count():
    """One layout: no ``0/? layouts``, no bar; the states expanded and the time taken."""
    from uarm_tui.commands.solve_progress import SolverStatus
    from uarm_tui.learn.solver import solve
    from uarm_tui.sim.factory import PickPlaceEnv

    status = SolverStatus(True, "solving the optimum", console=Console(file=io.StringIO(), width=80))
    with status:
        solve(PickPlaceEnv(), layout=0, progress=status)
    line = rendered(status.line.renderable(), 80)
    assert line.startswith("solving the optimum ") and "states expanded" in line and "taken" in line
    assert "?" not in line and "layouts" not in line and "━" not in line


def test_the_sweep_line_fits_80_columns():
    from uarm_tui.sweep.progress import SweepProgress

    p = SweepProgress(1_200, True, "pool", console=Console(file=io.StringIO(), width=80))
    with p:
        for k in range(300):
            p.advance(failed=k % 100 == 0)
    line = rendered(p.line.renderable(), 80)
    assert len(line) <= 80 and "300/1,200 runs" in line and "3 failed" in line and ETA.search(line), line
