"""``uarm-tui tui`` (and bare ``uarm-tui``): the Textual dashboard.

Every flag, the config file and the table are validated here, before Textual
takes over the terminal, so a mistake is a one-line error and exit status 2
rather than a screen that flashes and vanishes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from uarm_tui.commands.common import add_actor_flags, add_config, add_seed


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tui",
        help="the dashboard: watch the arm learn, read its learned values, step through replays (default command)",
        description="Open the dashboard on the default scene with an empty table, or on the scene of --config "
        "and the table of --table (training continues it). Keys are listed in the footer and in the "
        "command palette (ctrl+p).",
    )
    add_config(p)
    p.add_argument("--table", type=Path, metavar="PATH", help="a saved table (.npz) to show and continue training")
    add_seed(p, "run seed for a new table (default 0, or the table's)")
    from uarm_tui.learn.agents import DEFAULT_FEATURE_LEARNER, DEFAULT_LEARNER, learner_names  # light: names only

    p.add_argument("--agent", choices=learner_names(), metavar="AGENT", help=f"the learner of a new table, one of {', '.join(learner_names())} (default {DEFAULT_LEARNER}, {DEFAULT_FEATURE_LEARNER} with [scene] observation = \"features\"; a loaded table keeps its own); n switches it in the dashboard")
    add_actor_flags(p, ray=False)
    p.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS", help="refused here, with the reason: the dashboard's actors are local processes (train --actors N --ray runs them on Ray)")
    p.set_defaults(run=run)


RAY_REFUSED = (
    "--ray: the dashboard runs its actors as local processes (Ray takes seconds to start and its processes "
    "write to the terminal the dashboard draws on); use train --actors N --ray"
)


def run(args: argparse.Namespace) -> int:
    from uarm_tui.commands.run_settings import load_resumed, resolve_settings
    from uarm_tui.learn.agents import learners_for

    if getattr(args, "ray", None) is not None:
        from uarm_tui.errors import UarmError

        raise UarmError(RAY_REFUSED)
    settings = resolve_settings(args)
    loaded = load_resumed(settings)  # the table once its settings are known: bad bytes are refused before anything else
    features = settings.scene.features
    agent = settings.learner_name
    if agent not in learners_for(features):  # refused here, in one line, not inside the dashboard
        from uarm_tui.learn.agents import make_agent
        from uarm_tui.sim.factory import make_env

        make_agent(agent, None, settings.learn, make_env(settings.scene))
    from uarm_tui.learn.actors.actor import check_actors

    check_actors(agent, settings.learn)  # a learner actors cannot play for: one line now
    from uarm_tui.learn.agents import learner_entry

    if learner_entry(agent).needs_torch:
        require_torch_installed()  # without the [deep] extra: one line now; imported while the first screen shows
    check_terminal()

    from uarm_tui.ui.app import run_dashboard

    return run_dashboard(
        settings.scene, settings.learn, args.table, settings.seed, loaded=loaded, agent=agent, config=args.config,
        view_chosen=settings.view_chosen,
    )


def require_torch_installed() -> None:
    """Refuse in one line (exit 2) when torch is not installed, without importing it
    (seconds, cold: the dashboard imports it while its first screen is drawn)."""
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        from uarm_tui.errors import UarmError
        from uarm_tui.learn.function_values import INSTALL_HINT

        raise UarmError(INSTALL_HINT)


def check_terminal() -> None:
    """Refuse in one line (exit 2) unless stdin, stdout and stderr are all a terminal."""
    from uarm_tui.commands.common import not_terminals
    from uarm_tui.errors import UarmError

    # Textual reads keys from stdin and draws on stderr (stdout stays free), so all
    # three must be the terminal: with `2>log` it would draw into the file, blind.
    missing = not_terminals()
    if missing:
        verb = "is" if len(missing) == 1 else "are"
        raise UarmError(
            f"the dashboard needs a terminal, but {' and '.join(missing)} {verb} not one "
            "(it reads keys on stdin and draws on stderr); use train, test or replay --print in scripts"
        )
