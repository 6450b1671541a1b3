"""``train``'s live status line ends with the run: nothing left above the summary."""

from __future__ import annotations


def test_trains_status_line_is_gone_once_the_run_ends():
    """A line left at ``episode 2,502/10,000 ... ETA 2.0 s`` above the summary read as a run still going."""
    import io

    from rich.console import Console

    from uarm_tui.commands.train_output import ProgressBar
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.learn.run_state import RunState
    from uarm_tui.sim.factory import PickPlaceEnv

    out = io.StringIO()
    run = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(max_episodes=20, min_episodes=0), 0))
    with ProgressBar(True, run, None, console=Console(file=out, force_terminal=True, width=80)) as bar:
        run.observe(bar)
        for _ in range(20):
            run.run_one()
    assert bar.line.transient
    shown = out.getvalue()
    assert "episode 20/20" in shown and shown.endswith("\x1b[2K")  # drawn, then erased: the line is cleared last
