"""Every reward rule, reached by a scripted action sequence through ``PickPlaceEnv``.

The sequences are written in metres (lattice points), so each test reads as the
physical story it tells; the assertions check both the rule the environment
reports and the physical facts behind it (where the object and the bin ended up).
"""

from __future__ import annotations

import dataclasses

import pytest

from uarm_tui.sim import RULES, PickPlaceEnv, SceneConfig, SceneModel
from uarm_tui.sim.physics import fits_in_opening, touches_bin
from uarm_tui.sim.rules import RULE_BY_NUMBER

# The default scene: object at (-0.30, -0.10), bin centred at (-0.23, -0.09),
# gripper starting at (-0.30, -0.10, 0.14), straight above the object.
GRASP = (-0.30, -0.10, 0.02)  # tip between the object's base (0) and top (0.04)
LIFTED = (-0.30, -0.10, 0.08)
OVER_BIN = (-0.24, -0.10, 0.12)
OVER_WALL = (-0.26, -0.10, 0.12)
ASIDE = (-0.28, -0.10, 0.08)  # beside the object, away from the bin


def move(env: PickPlaceEnv, x: float, y: float, z: float) -> int:
    lat = env.lattice
    return lat.move_action(lat.index_of(x, 0), lat.index_of(y, 1), lat.index_of(z, 2))


def play(env: PickPlaceEnv, actions: list[int]) -> list[tuple]:
    """Steps from a fresh episode; every step's (obs, reward, terminated, truncated, info)."""
    env.reset(seed=0)
    out = []
    for a in actions:
        out.append(env.step(a))
    return out


@pytest.fixture(params=[False, True], ids=["physics", "cache"])
def env(request) -> PickPlaceEnv:
    return PickPlaceEnv(cache=request.param)


def assert_rule(step: tuple, number: int) -> None:
    _, reward, terminated, truncated, info = step
    rule = RULE_BY_NUMBER[number]
    assert info["rule"] == number, f"expected rule {number} ({rule.name}), got {info['rule']} ({info['rule_name']})"
    assert info["rule_name"] == rule.name
    assert reward == rule.reward
    assert terminated == rule.ends
    assert info["is_success"] == rule.success
    assert not truncated


def inside_space(scene: SceneConfig, x: float, y: float) -> bool:
    (x0, x1), (y0, y1), _ = scene.ranges()
    return x0 <= x <= x1 and y0 <= y <= y1


def test_the_table_is_the_reports():
    assert [(r.number, r.reward, r.ends, r.success) for r in RULES] == [
        (1, -10.0, True, False),
        (2, -10.0, True, False),
        (3, -10.0, True, False),
        (4, -3.0, False, False),
        (5, -3.0, False, False),
        (6, 5.0, False, False),
        (7, 10.0, True, True),
        (8, -1.0, False, False),
    ]


def test_rule_8_default_move(env):
    (step,) = play(env, [move(env, *GRASP)])
    assert_rule(step, 8)
    assert step[4]["state"]["object"] == "standing"


def test_rule_6_first_grasp_then_rule_7_into_the_bin(env):
    steps = play(env, [move(env, *GRASP), env.lattice.engage, move(env, *LIFTED), move(env, *OVER_BIN), env.lattice.disengage])
    for step, rule in zip(steps, (8, 6, 8, 8, 7)):
        assert_rule(step, rule)
    assert steps[1][4]["state"]["object"] == "held"
    assert steps[1][4]["state"]["grasp_level"] == 1
    final = steps[-1][4]
    assert final["state"]["object"] == "in_bin"
    assert final["bin"] == (env.scene.bin.x, env.scene.bin.y, 0.0)
    ox, oy, _ = final["object"]
    assert fits_in_opening(env.scene, ox, oy)
    assert sum(s[1] for s in steps) == 12.0


def test_rule_4_engaged_and_empty(env):
    steps = play(env, [env.lattice.engage, move(env, *ASIDE), env.lattice.disengage])
    assert_rule(steps[0], 4)  # closed in mid-air, 0.14 above the object
    assert_rule(steps[1], 4)  # a move that ends engaged and empty
    assert_rule(steps[2], 8)  # opening an empty gripper is harmless


def test_engaged_gripper_cannot_grasp(env):
    """Closing, then descending onto the object: a closed gripper cannot surround it."""
    steps = play(env, [env.lattice.engage, move(env, *GRASP)])
    assert_rule(steps[0], 4)
    assert_rule(steps[1], 2)


def test_rule_5_release_beside_the_bin_then_grasp_again(env):
    lat = env.lattice
    down_again = (ASIDE[0], ASIDE[1], GRASP[2])
    steps = play(env, [move(env, *GRASP), lat.engage, move(env, *LIFTED), move(env, *ASIDE), lat.disengage,
                       move(env, *down_again), lat.engage])
    assert_rule(steps[4], 5)
    info = steps[4][4]
    assert info["state"]["object"] == "standing"
    assert info["state"]["object_xy"] == ASIDE[:2]
    assert info["object"] == (ASIDE[0], ASIDE[1], 0.0)  # dropped straight down
    assert info["state"]["grasped_before"] is True
    assert_rule(steps[5], 8)  # descending straight onto it again: no knock
    assert_rule(steps[6], 8)  # grasped again, but rule 6 pays only the first time
    assert steps[6][4]["state"]["object"] == "held"


def test_rule_2_release_on_a_wall_topples(env):
    lat = env.lattice
    steps = play(env, [move(env, *GRASP), lat.engage, move(env, *LIFTED), move(env, *OVER_WALL), lat.disengage])
    assert_rule(steps[3], 8)  # carried above the rim: free
    assert_rule(steps[4], 2)
    ox, oy, _ = steps[4][4]["object"]
    assert touches_bin(env.scene, ox, oy) and not fits_in_opening(env.scene, ox, oy)


def test_rule_2_knocked_by_leaving_sideways(env):
    """Surrounding the object from above, then moving away sideways at its height."""
    steps = play(env, [move(env, *GRASP), move(env, *ASIDE[:2], GRASP[2])])
    assert_rule(steps[1], 2)
    ox, oy, _ = steps[1][4]["object"]
    assert inside_space(env.scene, ox, oy)
    assert (ox, oy) != (env.scene.object.x, env.scene.object.y)  # it was pushed


def test_rule_3_gripper_into_the_bin_wall(env):
    (step,) = play(env, [move(env, -0.26, -0.10, 0.02)])
    assert_rule(step, 3)
    bx, by, angle = step[4]["bin"]
    b = env.scene.bin
    assert (bx, by, angle) != (b.x, b.y, 0.0)


def test_rule_3_carrying_the_object_below_the_rim_pushes_the_bin(env):
    lat = env.lattice
    steps = play(env, [move(env, *GRASP), lat.engage, move(env, -0.30, -0.10, 0.04), move(env, -0.24, -0.10, 0.04)])
    assert_rule(steps[2], 8)
    assert_rule(steps[3], 3)
    assert steps[3][4]["bin"] != (env.scene.bin.x, env.scene.bin.y, 0.0)


def test_travelling_above_the_rim_is_free(env):
    (step,) = play(env, [move(env, -0.22, -0.08, 0.10)])  # starts at 0.14, ends above the rim (0.08)
    assert_rule(step, 8)


def test_rule_1_pushed_out_of_the_space(env):
    """Approaching at the object's height from +x and pushing it towards x = -0.32."""
    steps = play(env, [move(env, -0.28, -0.10, 0.02), move(env, -0.30, -0.10, 0.02)])
    assert_rule(steps[0], 8)
    assert_rule(steps[1], 1)
    ox, oy, _ = steps[1][4]["object"]
    assert not inside_space(env.scene, ox, oy)
    assert steps[1][4]["state"]["object"] == "outside"


def find_push_out(model: SceneModel, depth: int = 2) -> list[int]:
    """The first move sequence (breadth-first, moves only) that ends in rule 1."""
    layer = [(model.start_state, [])]
    for _ in range(depth):
        nxt = []
        for s, acts in layer:
            for a in range(model.lattice.n_moves):
                t = model.step(s, a)
                if t.rule.number == 1:
                    return acts + [a]
                if not t.terminated:
                    nxt.append((t.state, acts + [a]))
        layer = nxt
    raise AssertionError(f"no move sequence of at most {depth} actions pushes the object out")


def test_rule_1_found_by_searching_the_simulator():
    actions = find_push_out(SceneModel(cache=True))
    env = PickPlaceEnv(cache=False)
    steps = play(env, actions)
    assert_rule(steps[-1], 1)
    ox, oy, _ = steps[-1][4]["object"]
    assert not inside_space(env.scene, ox, oy)


def test_priority_outside_beats_toppled():
    """A push out of the space also knocks the object over; rule 1 decides."""
    from uarm_tui.sim.rules import Facts, decide

    assert decide(Facts(outside=True, toppled=True, bin_displaced=True)).number == 1
    assert decide(Facts(toppled=True, bin_displaced=True, engaged_empty=True)).number == 2
    assert decide(Facts(bin_displaced=True, engaged_empty=True)).number == 3
    assert decide(Facts(engaged_empty=True, released_outside_bin=True)).number == 4
    assert decide(Facts(released_outside_bin=True, first_grasp=True)).number == 5
    assert decide(Facts(first_grasp=True, released_in_bin=True)).number == 6
    assert decide(Facts(released_in_bin=True)).number == 7
    assert decide(Facts()).number == 8


def test_truncated_after_max_actions(env):
    steps = play(env, [env.lattice.disengage] * env.scene.max_actions)
    assert len(steps) == 100
    for i, (_, reward, terminated, truncated, info) in enumerate(steps, start=1):
        assert info["rule"] == 8 and reward == -1.0 and not terminated
        assert truncated == (i == env.scene.max_actions)


def test_truncation_follows_the_scene_setting():
    env = PickPlaceEnv(dataclasses.replace(SceneConfig(), max_actions=7))
    lat = env.lattice
    steps = play(env, [move(env, *GRASP), lat.engage] + [lat.engage] * 5)
    assert [s[3] for s in steps] == [False] * 6 + [True]
    env.reset()
    _, _, _, truncated, _ = env.step(lat.disengage)
    assert not truncated  # the count restarts with the episode


def test_success_on_the_last_allowed_action_is_not_truncated():
    env = PickPlaceEnv(dataclasses.replace(SceneConfig(), max_actions=5))
    lat = env.lattice
    steps = play(env, [move(env, *GRASP), lat.engage, move(env, *LIFTED), move(env, *OVER_BIN), lat.disengage])
    _, _, terminated, truncated, info = steps[-1]
    assert terminated and not truncated and info["is_success"]


def test_stepping_after_the_end_is_refused(env):
    play(env, [move(env, -0.26, -0.10, 0.02)])
    with pytest.raises(ValueError, match="reset"):
        env.step(0)
