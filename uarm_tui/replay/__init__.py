"""Replays: record episodes to versioned JSON Lines files, load them safely, verify and print them.

``format`` (the file), ``recorder`` (which episodes, which names), ``verify``
(re-run in a fresh simulator), ``frames`` and ``printing`` (headless views),
``listing`` (a directory of replays).
"""

from uarm_tui.replay.format import FORMAT, VERSION, Replay, ReplayExistsError, load_replay, save_replay
from uarm_tui.replay.listing import list_replays, scan_replays
from uarm_tui.replay.recorder import ReplayRecorder, replay_name

__all__ = [
    "FORMAT",
    "VERSION",
    "Replay",
    "ReplayExistsError",
    "ReplayRecorder",
    "list_replays",
    "load_replay",
    "replay_name",
    "save_replay",
    "scan_replays",
]
