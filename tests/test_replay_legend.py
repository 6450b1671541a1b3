"""``replay --print``: the drawing's legend is wrapped between its items, never inside one."""

from __future__ import annotations

from pathlib import Path

import pytest

from uarm_tui.replay.format import load_replay
from uarm_tui.replay.printing import make_console, render_replay
from uarm_tui.sim.factory import glyphs

SHIPPED = Path(__file__).resolve().parents[1] / "replays" / "default-test.jsonl"


@pytest.mark.parametrize("width", [60, 80, 120])
def test_every_legend_item_is_whole_on_one_line(width):
    console = make_console(width)
    with console.capture() as out:
        console.print(render_replay(load_replay(SHIPPED), width=width))
    lines = out.get().splitlines()
    assert all(len(line) <= width for line in lines)
    for item in glyphs.legend_items():
        assert any(item in line for line in lines), (item, lines[-5:])

