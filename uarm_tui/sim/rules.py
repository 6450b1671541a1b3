"""The seed report's reward table, applied in priority order: the first rule that holds decides.

The table itself (:data:`~uarm_tui.sim.interface.RULES`) is part of the contract,
since replays and the dashboard name rules by number; this module decides.
Each rule carries its own facts: the :class:`Facts` field that triggers it
(``condition``) and the terminal :class:`~uarm_tui.sim.interface.Place` the
object ends in (``place``). ``decide`` and the model read them from the rule, so
inserting or reordering a rule cannot silently shift another one's meaning.
"""

from __future__ import annotations

import dataclasses

from uarm_tui.sim.interface import RULE_BY_NUMBER, RULES, Rule

__all__ = ["DEFAULT_RULE", "Facts", "REWARDS", "RULES", "RULE_BY_NAME", "RULE_BY_NUMBER", "Rule", "decide"]


@dataclasses.dataclass(frozen=True)
class Facts:
    """What an action did, as the reward table needs to know it."""

    outside: bool = False
    toppled: bool = False
    bin_displaced: bool = False
    engaged_empty: bool = False
    released_outside_bin: bool = False
    first_grasp: bool = False
    released_in_bin: bool = False


RULE_BY_NAME = {r.name: r for r in RULES}
REWARDS = frozenset(r.reward for r in RULES)
_CONDITIONAL = tuple(r for r in RULES if r.condition is not None)
(DEFAULT_RULE,) = (r for r in RULES if r.condition is None)


def decide(f: Facts) -> Rule:
    """The first rule of the table whose condition holds (the default rule if none)."""
    for rule in _CONDITIONAL:
        if getattr(f, rule.condition):  # type: ignore[arg-type]
            return rule
    return DEFAULT_RULE
