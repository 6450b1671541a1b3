"""The replay format's names and limits (version 1), shared by the writer and the checks."""

from __future__ import annotations

from uarm_tui.sim.interface import TERMINAL_PLACES, Place

FORMAT = "uarm-tui-replay"
VERSION = 1
SUFFIX = ".jsonl"
TAGS = ("first-success", "first-optimal", "every", "test", "play")
HUMAN = "human"  # the agent of an episode a person played in the dashboard: every action chosen, none drawn
MAX_FILE_BYTES = 64 * 1024 * 1024  # ~20x a 100-action episode of a big scene
MAX_LINE_BYTES = 4 * 1024 * 1024  # one step: 62 Q-values and <= 30 path points take ~4 kB
MAX_SEED = 2**63
MAX_EPISODE = 10**12
MAX_REWARD = 1e6
DRAWN = -1  # "layout" of a uniform scene's training episode: a layout drawn for it alone, placed by "layout_at"
OBJECT_STATUSES = (Place.STANDING, Place.HELD, *TERMINAL_PLACES)

HEADER_KEYS = (
    "format", "version", "package_version", "created", "tag", "agent", "seed", "episode",
    "greedy", "epsilon", "rng", "table_checksum", "outcome", "scene_digest", "scene", "learn",
    "layout",  # only for scenes with random layouts: the episode's start layout (-1, DRAWN: a uniform scene's drawn one)
    "layout_at",  # with "layout" (written since it exists; required with -1): that layout's object and bin centres, {"object": [x, y], "bin": [x, y]}
    "start",  # only for exploring starts: the gripper's start lattice point [ix, iy, iz]
    "actor",  # only for a run with parallel actors: which actor played the episode (0 to 63)
)  # fmt: skip
OUTCOME_KEYS = ("success", "return", "actions", "explorations", "truncated", "rule", "rule_name")
STEP_KEYS = (
    "index", "action", "label", "explored", "reward", "rule", "rule_name", "obs", "next_obs",
    "q_values", "gripper", "gripper_level", "engaged", "holding", "object", "object_status",
    "bin", "path",
)  # fmt: skip
