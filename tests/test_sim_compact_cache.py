"""The transition cache keeps each transition in few bytes: one shared copy of each
next state and its description, ``info`` assembled when asked for. Checked against
descriptions built afresh (not the shared ones), and against the caller's ownership
of what ``step`` hands out."""

from __future__ import annotations

import random
import tracemalloc
from pathlib import Path

import pytest

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import load_scene, make_env, scene_model
from uarm_tui.sim.transition import step_info

WIDE = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "wide.toml")


def walk(model, episodes: int, seed: int, first_layout: int = 0) -> list:
    """Random walks from the layouts' starts through ``model.step``: the transitions met."""
    rng = random.Random(seed)
    out = []
    for k in range(first_layout, first_layout + episodes):
        s = model.start_state_of(k % len(model.layouts))
        for _ in range(40):
            t = model.step(s, rng.randrange(model.n_actions))
            out.append(t)
            if t.rule.ends:
                break
            s = t.state
    return out


@pytest.fixture(scope="module")
def model():
    return scene_model(WIDE)


def test_info_is_the_one_built_afresh_from_the_state(model):
    """Every transition's ``info`` equals ``step_info`` computed from its own fields
    with a fresh ``describe``: sharing changes no value."""
    for t in walk(model, 200, 1):
        assert t.info == step_info(model.codec, t.state, t.rule, t.path, t.object, t.bin)
        assert t.obs == model.codec.encode(t.state)


def test_transitions_into_one_state_share_its_copy_and_description(model):
    by_code: dict[int, object] = {}
    shared = 0
    for t in walk(model, 200, 2):
        first = by_code.setdefault(t.obs, t)
        if first is not t:
            assert t.state is first.state and t.described is first.described
            shared += 1
    assert shared > 100  # the walks do meet states twice


def test_what_step_hands_out_is_the_callers_own():
    """Changing one step's ``info`` (or its ``state``) changes no later step's."""
    env = make_env(SceneConfig())
    env.reset(seed=0)
    _, _, _, _, first = env.step(0)
    expected = {**first, "state": dict(first["state"])}
    first["state"]["engaged"] = "changed"
    first["rule_name"] = "changed"
    env.reset(seed=0)
    _, _, _, _, again = env.step(0)
    assert again == expected


def test_a_cached_transition_takes_a_few_hundred_bytes():
    """Bytes allocated per newly cached transition over random walks of the wide
    scene: 1,123 when each kept its own built ``info``, about 370 now."""
    m = scene_model(WIDE)
    walk(m, 300, 3)  # the lattice's, physics' and layouts' own memos fill first
    tracemalloc.start()
    try:
        n0, b0 = m.cache_size, tracemalloc.get_traced_memory()[0]
        walk(m, 1500, 4, first_layout=300)
        per = (tracemalloc.get_traced_memory()[0] - b0) / (m.cache_size - n0)
    finally:
        tracemalloc.stop()
    assert m.cache_size - n0 > 10_000
    assert per < 700, per
