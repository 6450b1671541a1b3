"""The start layouts are counted from the settings before any is built: the count
equals a brute-force count, and a scene that makes millions is refused in one
line without the enumerator ever running (before: 43 s and 1.4 GB, then the refusal)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from cli_helpers import cli
from uarm_tui.errors import UarmError
from uarm_tui.sim import layouts, uniform
from uarm_tui.sim.config import MAX_LAYOUTS, BinSpec, LayoutSpec, ObjectSpec, SceneConfig
from uarm_tui.sim.factory import load_scene, scene_from_mapping
from uarm_tui.sim.layouts import count_layouts

SCENES = Path(__file__).resolve().parent.parent / "scenes"


def brute_force(scene: SceneConfig) -> int:
    """Every (object, bin) pair counted from the definitions (docs/simulator.md), one by
    one: the object on any interior lattice xy with its footprint inside the space; the
    bin any whole number of steps from its centre, inside the space, with a drop point
    (an interior lattice xy whose dropped object fits its opening); the two clear."""
    nx, ny, _ = scene.counts()
    (x0, x1), (y0, y1), _ = scene.ranges()
    s, o, b = scene.step, scene.object, scene.bin
    interior = [(round(x0 + i * s, 10), round(y0 + j * s, 10)) for i in range(1, nx - 1) for j in range(1, ny - 1)]
    if not scene.layout.random:
        return 1
    objects = [(o.x, o.y)] if scene.layout.object == "fixed" else [
        (x, y) for x, y in interior if x0 < x - o.radius and x + o.radius < x1 and y0 < y - o.radius and y + o.radius < y1
    ]
    if scene.layout.bin == "fixed":
        bins = [(b.x, b.y)]
    else:
        bins = []
        for i in range(-nx, nx + 1):
            for j in range(-ny, ny + 1):
                cx, cy = round(b.x + i * s, 10), round(b.y + j * s, 10)
                inside = x0 <= cx - b.half_width + 1e-9 and cx + b.half_width <= x1 + 1e-9 and \
                    y0 <= cy - b.half_depth + 1e-9 and cy + b.half_depth <= y1 + 1e-9
                if inside and any(layouts.fits_in_opening(scene, px, py, (cx, cy)) for px, py in interior):
                    bins.append((cx, cy))
    reach = o.radius + scene.gripper.radius
    count = 0
    for ox, oy in objects:
        for cx, cy in bins:
            dx = max(abs(ox - cx) - b.half_width, 0.0)
            dy = max(abs(oy - cy) - b.half_depth, 0.0)
            count += math.hypot(dx, dy) > reach
    return count


def scene(**layout: str) -> SceneConfig:
    """A scene of 15 x 8 interior points with a bin off the lattice."""
    return SceneConfig(
        x_range=(-0.36, -0.04), y_range=(-0.2, -0.02), actions="relative",
        object=ObjectSpec(x=-0.3, y=-0.1), bin=BinSpec(x=-0.191, y=-0.083, half_depth=0.02),
        layout=LayoutSpec(**layout),
    )


SMALL = {
    "default": SceneConfig(),
    "wide": load_scene(SCENES / "wide.toml"),
    "deep": load_scene(SCENES / "deep.toml"),
    "object": scene(object="random"),
    "bin": scene(bin="random"),
    "both": scene(object="random", bin="random"),
    "both-large-object": dataclasses.replace(scene(object="random", bin="random"), object=ObjectSpec(x=-0.3, y=-0.1, radius=0.012)),
}


@pytest.mark.parametrize("name", SMALL)
def test_the_count_is_the_brute_force_count_and_the_enumerated_one(name):
    s = SMALL[name]
    expected = brute_force(s)
    assert count_layouts(s) == expected == len(layouts.enumerate_layouts(s).layouts)


def test_a_few_small_scenes_have_many_layouts():
    """The reference is not trivially 0 or 1 on the scenes above."""
    assert brute_force(SMALL["both"]) > 100 and brute_force(SMALL["bin"]) > 10


BIG = {"x_range": [-0.5, 0.5], "y_range": [-0.3, 0.3], "z_range": [0.0, 0.06], "start": [-0.3, -0.1, 0.06],
       "actions": "relative", "layout": {"object": "random", "bin": "random"}}


@pytest.fixture
def no_enumeration(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("the layouts were enumerated")

    for module in (uniform, layouts):  # sim.factory reaches them through sim.uniform
        monkeypatch.setattr(module, "enumerate_layouts", refuse)
    for name in ("object_positions", "bin_positions", "drop_points"):
        monkeypatch.setattr(layouts, name, refuse)


def test_a_scene_of_millions_of_layouts_is_refused_without_enumerating_them(no_enumeration, tmp_path):
    s = SceneConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in BIG.items() if k != "layout"},
                    layout=LayoutSpec(**BIG["layout"]))
    n = count_layouts(s)
    assert n > 1_000_000
    with pytest.raises(UarmError, match=rf"scene.layout makes {n:,} layouts; at most {MAX_LAYOUTS:,} are supported"):
        scene_from_mapping(BIG, "big.toml")
    path = tmp_path / "big.toml"
    path.write_text(
        "[scene]\nx_range = [-0.5, 0.5]\ny_range = [-0.3, 0.3]\nz_range = [0.0, 0.06]\nstart = [-0.3, -0.1, 0.06]\n"
        'actions = "relative"\n[scene.layout]\nobject = "random"\nbin = "random"\n'
    )
    rc, out, err = cli("solve", "--config", str(path))
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert str(path) in err and f"{n:,} layouts" in err and f"{MAX_LAYOUTS:,}" in err


def test_a_scene_without_a_bin_position_is_refused_without_enumerating(no_enumeration):
    """A random bin with no drop point anywhere (the lattice misses every opening) is
    counted as no layout, as before, but without scanning each position's drop points."""
    data = {"step": 0.1, "x_range": [-0.4, 0.4], "y_range": [-0.4, 0.4], "z_range": [0.0, 0.3], "start": [-0.3, -0.3, 0.3],
            "object": {"x": -0.3, "y": -0.3, "height": 0.1}, "physics": {"substep": 0.001},
            "bin": {"x": 0.25, "y": 0.25, "half_width": 0.02, "half_depth": 0.02, "height": 0.1},
            "layout": {"bin": "random"}}
    with pytest.raises(UarmError, match="has no valid layout"):
        scene_from_mapping(data, "s.toml")
