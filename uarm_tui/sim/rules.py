"""The seed report's reward table, applied in priority order: the first rule that holds decides."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Rule:
    number: int
    name: str
    reward: float
    ends: bool
    success: bool
    text: str


RULES: tuple[Rule, ...] = (
    Rule(1, "invalid_state", -10.0, True, False, "object outside the active space (invalid state)"),
    Rule(2, "toppled", -10.0, True, False, "object toppled"),
    Rule(3, "bin_displaced", -10.0, True, False, "bin displaced"),
    Rule(4, "engaged_empty", -3.0, False, False, "gripper ends the action engaged and empty"),
    Rule(5, "missed_bin", -3.0, False, False, "held object released but not into the bin"),
    Rule(6, "first_grasp", 5.0, False, False, "object grasped for the first time this episode"),
    Rule(7, "in_bin", 10.0, True, True, "object released into the bin, standing, bin in place"),
    Rule(8, "default", -1.0, False, False, "anything else"),
)
RULE_BY_NUMBER = {r.number: r for r in RULES}
REWARDS = frozenset(r.reward for r in RULES)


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


def decide(f: Facts) -> Rule:
    """The first rule of the table whose condition holds."""
    if f.outside:
        return RULES[0]
    if f.toppled:
        return RULES[1]
    if f.bin_displaced:
        return RULES[2]
    if f.engaged_empty:
        return RULES[3]
    if f.released_outside_bin:
        return RULES[4]
    if f.first_grasp:
        return RULES[5]
    if f.released_in_bin:
        return RULES[6]
    return RULES[7]
