"""Where a training run starts: the one type the run and the dashboard take.

A new run is ``RunState(learn, seed, learner_name)``; a resumed one also carries what
its table file saved: the values, the progress, the history of the runs that
trained it and why the last one stopped (:meth:`RunState.resume`).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from uarm_tui.learn.agents import DEFAULT_LEARNER, function_learners
from uarm_tui.learn.config import LearnConfig

if TYPE_CHECKING:
    from uarm_tui.learn.storage import LoadedTable
    from uarm_tui.learn.values import LearnedValues


@dataclasses.dataclass
class Progress:
    """Everything a resumed run needs besides the table (saved in its manifest)."""

    episodes: int = 0
    successes: int = 0
    steps: int = 0
    first_success: int | None = None
    first_optimal: int | None = None


@dataclasses.dataclass(frozen=True)
class RunState:
    """A run's settings and, when it continues a table, that table's state.

    ``values`` None: fresh values (the learner's class makes them). ``progress``
    is copied by the run, never changed here."""

    learn: LearnConfig
    seed: int
    learner_name: str = DEFAULT_LEARNER
    values: "LearnedValues | None" = None
    progress: Progress | None = None
    history: tuple[dict[str, Any], ...] = ()
    stop_reason: str | None = None

    @classmethod
    def resume(
        cls, loaded: "LoadedTable", learn: LearnConfig | None = None, seed: int | None = None,
        learner_name: str | None = None,
    ) -> "RunState":
        """Continue a saved table: its values, progress, history and stop, with
        ``learn`` (default the table's), ``seed`` and ``learner_name`` (default the table's)."""
        learn = loaded.learn if learn is None else learn
        if loaded.agent in function_learners() and loaded.progress["episodes"] > 0:  # an exploration memory was lost
            learn = without_lost_memory(learn)
        return cls(
            learn, loaded.seed if seed is None else seed, learner_name or loaded.agent, loaded.values, Progress(**loaded.progress),
            tuple(loaded.manifest.get("history", [])), loaded.manifest.get("stop_reason"),
        )


def without_lost_memory(learn: LearnConfig) -> LearnConfig:
    """A resumed function learner's settings: no optimism for untried pairs and no
    guide. Which pairs were tried (and the guide table) live only in memory; a
    resumed run that counted every pair as untried again would pull every learnt
    value back up to ``q_init`` (measured on the wide scene: a run with 48 of 48
    training layouts optimal had 0 of 48 after 2,000 resumed episodes), so it
    explores by epsilon alone."""
    net = learn.network
    if not net.untried_first and net.guide == 0:
        return learn
    return dataclasses.replace(learn, network=dataclasses.replace(net, untried_first=False, guide=0.0))
