"""The dashboard with relative moves and egocentric observations: the heatmap's
compass of the eight actions, the position view read through ``env.observe``,
play mode stepping one lattice step per key, and training an egocentric scene."""

from __future__ import annotations

from pathlib import Path

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.qtable import QTable
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import load_scene
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.models.heatmap_model import ACTIONS, COMPASS, POSITIONS, describe_state, heat_views
from uarm_tui.ui.screens.play import PlayScreen, RelativePlayScreen
from uarm_tui.ui.screens.training import TrainingScreen
from uarm_tui.ui.widgets.heatmap import Heatmap, layout
from uarm_tui.learn.run_state import RunState

from ui_helpers import run_async, screen_text, wait_for, press, settle

ROOT = Path(__file__).resolve().parents[1]
FINE = load_scene(ROOT / "scenes" / "fine.toml")
EGO = SceneConfig(actions="relative", observation="egocentric")  # the default scene, seen from the gripper
NEVER_STOP = LearnConfig(min_episodes=10**6, max_episodes=10**6)


@pytest.fixture(scope="module")
def fine_model() -> SceneModel:
    return SceneModel(FINE)


@pytest.fixture(scope="module")
def ego_model() -> SceneModel:
    return SceneModel(EGO)


def make_app(tmp_path: Path, scene: SceneConfig, model: SceneModel, learn: LearnConfig = NEVER_STOP) -> UarmApp:
    return UarmApp(DashboardContext(scene, learn, 0, table_dir=tmp_path / "tables", replay_dir=tmp_path / "replays", model=model))


def training(app: UarmApp) -> TrainingScreen:
    screen = app.screen
    assert isinstance(screen, TrainingScreen)
    return screen


async def train_episodes(pilot, screen: TrainingScreen, n: int) -> None:
    """``n`` episodes, then wait until the worker rests (the table is then safe to read)."""
    for _ in range(n):
        await press(pilot, "e")
    await wait_for(pilot, lambda: screen.history.count >= n and not screen.session.busy, what=f"{n} episodes")


# --- the compass ------------------------------------------------------------------


@run_async
async def test_fine_scene_heatmap_is_a_compass_of_the_eight_actions(tmp_path, fine_model):
    app = make_app(tmp_path, FINE, fine_model)
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot)
        screen = training(app)
        await train_episodes(pilot, screen, 3)
        data = screen.heatmap_data()
        assert data.view == ACTIONS and data.shape == COMPASS
        table = screen.session.run_.values
        values = table.values(screen.frame.q_obs)
        assert sorted(c.key for c in data.cells()) == list(range(8))
        for a in range(8):
            assert data.cell(a).value == pytest.approx(values[a])
        assert data.best == int(max(range(8), key=lambda a: (values[a], -a)))
        # the moves that cannot leave the start's cell are marked ("up", on the top plane, at least)
        lat, env = screen.env.lattice, screen.env
        start = env.decode(env.start_obs).gripper
        assert set(data.blocked) == {a for a in range(6) if lat.blocked(start, a)} and lat.relative_action(2, 1) in data.blocked
        text = screen_text(app)
        for word in ("x/y (from above)", "+y ↑", "-x ←", "→ +x", "-y ↓", "up", "down", "engage", "disengage"):
            assert word in text, word
        assert "blocked here" in text
        # each value is drawn on its arrow's row, in compass order
        heat = screen.query_one(Heatmap)
        lines, boxes = layout(data, heat.content_region.width, heat.cursor)
        where = {b.key: (b.y, b.x0) for b in boxes}
        plus_y, minus_x, plus_x, minus_y = (where[lat.relative_action(*m)] for m in ((1, 1), (0, -1), (0, 1), (1, -1)))
        assert plus_y[0] < minus_x[0] == plus_x[0] < minus_y[0]
        assert minus_x[1] < plus_y[1] < plus_x[1] and minus_x[1] < minus_y[1] < plus_x[1]
        # the cursor walks the compass and names the move under it
        heat.set_cursor(lat.relative_action(0, -1))
        await press(pilot, "right")
        assert heat.cursor == lat.relative_action(0, 1)
        await press(pilot, "up")
        assert heat.cursor == lat.relative_action(1, 1)
        await press(pilot, "down")
        assert heat.cursor == lat.relative_action(1, -1)  # across the centre, to -y
        heat.set_cursor(lat.relative_action(2, 1))
        await settle(pilot)
        assert f"cursor: move up (blocked here)  Q = " in screen_text(app)


@pytest.mark.parametrize("width", [30, 38, 50, 80])
def test_compass_fits_narrow_and_wide_panels(width):
    from uarm_tui.sim.lattice import Lattice
    from uarm_tui.ui.models.heatmap_model import action_view

    lat = Lattice(FINE)
    values = [-1.25, -2.5, 3.75, -10.25, 0.0, 12.0, -3.0, -2.0]
    data = action_view(lat, values, "t", note="n", blocked={2})
    lines, boxes = layout(data, width, None)
    assert {b.key for b in boxes} == set(range(8))
    assert all(len(line) <= width for line in lines)
    texts = {b.key: lines[b.y].plain[b.x0 : b.x1] for b in boxes}
    assert texts[5].startswith("*") and "12" in texts[5]  # greedy: "down"
    assert "3.75" in texts[2] and "-2.5" in texts[1] and "-10.2" in texts[3]
    assert data.cell(2).label == "move +y (blocked here)" and data.cell(0).label == "move +x"


# --- the position view through env.observe -----------------------------------------


def test_position_view_reads_the_table_at_each_cells_observation(ego_model):
    env = PickPlaceEnv(EGO, model=ego_model)
    lat, codec = env.lattice, env.codec
    start = env.start_obs  # a state code
    state = codec.decode(start)
    table = QTable(env.observation_space.n, env.action_space.n)
    cells = [lat.cell(ix, 2, iz) for ix in range(1, 5) for iz in range(1, 4)]
    for k, cell in enumerate(cells):
        obs = env.observe(codec.encode(state._replace(gripper=cell)))
        table.row(obs)[k % lat.n_actions] = 1.0 + k / 4
    # the observations are not the state codes: a table read by code would show nothing
    assert not any(codec.encode(state._replace(gripper=c)) in table.rows for c in cells)
    heat = heat_views(lat, codec, table, start, "t", env.observe, env.view)
    pos = heat.of(POSITIONS)
    shown = 0
    for cell in range(lat.n_cells):
        obs = env.observe(codec.encode(state._replace(gripper=cell)))
        value = pos.cell(cell).value
        if obs in table.rows:
            assert value == pytest.approx(table.best_value(obs))
            shown += 1
        else:
            assert value is None
    assert shown >= len(cells)
    assert pos.current == state.gripper
    assert pos.best in cells and pos.cell(pos.best).value == pytest.approx(max(table.best_value(o) for o in table.rows))
    note = heat.of(ACTIONS).note
    assert "sees: " + env.view.describe(env.observe(start)) in note


# --- play mode ------------------------------------------------------------------------


PLAY_KEYS = ("pagedown", "d", "left", "up", "right", "down", "u", "pageup", "e", "r")
PLAY_MOVES = ((2, -1), (2, -1), (0, -1), (1, 1), (0, 1), (1, -1), (2, 1), (2, 1))  # then engage, disengage


@run_async
async def test_play_mode_steps_with_the_relative_keys(tmp_path, fine_model):
    app = make_app(tmp_path, FINE, fine_model)
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot)
        await press(pilot, "p")
        await wait_for(pilot, lambda: isinstance(app.screen, PlayScreen), what="the play screen")
        screen = app.screen
        assert isinstance(screen, RelativePlayScreen)
        text = screen_text(app)
        for word in ("-x", "+x", "+y", "-y", "u up", "d down", "e engage", "r release"):
            assert word in text, word
        blocked = screen.play.blocked_moves()
        assert "up" in blocked and "blocked  " + ", ".join(blocked) in text  # the start is on the top plane
        await press(pilot, *PLAY_KEYS)
        await settle(pilot)
        lat = screen.play.lattice
        want = [lat.relative_action(axis, sign) for axis, sign in PLAY_MOVES] + [lat.engage, lat.disengage]
        assert [r.action for r in screen.play.records] == want
        assert [r.label for r in screen.play.records][:3] == ["move down", "move down", "move -x"]
        # the same actions in a fresh environment: the same rewards and the same gripper
        env = PickPlaceEnv(FINE, model=fine_model)
        env.reset(seed=0)
        rewards = [env.step(a)[1] for a in want]
        assert [r.reward for r in screen.play.records] == rewards
        assert screen.play.records[-1].gripper == pytest.approx(env.snapshot().gripper)
        x, y, z = env.snapshot().gripper
        assert f"at ({x:.2f}, {y:.2f}, {z:.2f})" in screen_text(app)
        assert f"{len(want)} of at most" in screen_text(app)


# --- training an egocentric scene ---------------------------------------------------


@run_async
async def test_an_egocentric_scene_trains_and_steps_in_the_dashboard(tmp_path, ego_model):
    app = make_app(tmp_path, EGO, ego_model)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot)
        screen = training(app)
        await train_episodes(pilot, screen, 5)
        env, table = screen.session.env, screen.session.run_.values
        assert screen.frame.q_obs == env.observe(env.start_obs)
        data = screen.heatmap_data()
        assert data.shape == COMPASS and "sees:" in data.note
        for a in range(8):
            assert data.cell(a).value == pytest.approx(table.values(env.observe(env.start_obs))[a])
        # step three actions (too few to end an episode from the start): the heatmap
        # follows the env's state, read through observe
        for k in range(1, 4):
            await press(pilot, "a")
            await wait_for(pilot, lambda: not screen.session.busy and f"after step {k}" in screen.heatmap_data().title, what=f"step {k}")
        assert screen.frame.in_episode
        code = env.encode(env.state)
        assert screen.frame.q_obs == env.observe(code) != code
        data = screen.heatmap_data()
        assert data.blocked == tuple(a for a in range(6) if env.lattice.blocked(env.state.gripper, a))
        assert data.note.startswith(describe_state(env.codec, env.state))
        await press(pilot, "v")
        await settle(pilot)
        pos = screen.heatmap_data()
        assert pos.view == POSITIONS and pos.current == env.state.gripper
        here = pos.cell(pos.current)
        if screen.frame.q_obs in table.rows:
            assert here.value == pytest.approx(table.best_value(screen.frame.q_obs))
        else:
            assert here.value is None
        assert "Traceback" not in screen_text(app)


def test_the_pick_from_map_counts_held_out_layouts_apart():
    """With a held-out split, the map's summary says how the greedy policy does on
    the layouts it never trained on (measured like the rest, through test_layouts)."""
    import dataclasses as dc

    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.learn.run import TrainingRun
    from uarm_tui.sim.config import LayoutSpec, SceneConfig
    from uarm_tui.sim.env import PickPlaceEnv
    from uarm_tui.ui.models.pickmap_model import pick_map
    from uarm_tui.ui.widgets.pickmap import summary

    scene = dc.replace(SceneConfig(), actions="relative", layout=LayoutSpec(object="random", held_out=0.25))
    trainer = TrainingRun(PickPlaceEnv(scene), RunState(LearnConfig(max_episodes=50, min_episodes=0), 0))
    list(trainer.episodes())
    picks = pick_map(trainer)
    held = trainer.env.held_out_layouts
    assert picks.held_out == held and [m.index for m in picks.held_out_marks()] == list(held)
    won = sum(trainer.test_layouts([k])[0].result.success for k in held)
    assert f"held out (never trained on): {won} of {len(held)} succeed" in summary(picks)
