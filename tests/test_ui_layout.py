"""Every panel's text fits at 80x24 and at 120x40: nothing a widget means to show
is cut off at its edge, the keys are all visible, and the scene keeps its status
lines; and every panel shows its essential content (every level of the Q-table,
the gripper's cell, the scale, the legend, the charts' levels, the pick-from
map's marks, the replay's grip actions), at 80x24 one page of panels at a time
(tab turns the page). Checked against the picture itself (Textual's public
screenshot, read back as text) for the default, fine and wide scenes, the
pick-from map and the replay screen."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.replay.format import load_replay
from uarm_tui.sim import glyphs
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.widgets.lines import LinesWidget, plain, wrap
from uarm_tui.ui.widgets.scene_view import SceneView, status_lines

from ui_helpers import run_async, screen_text, wait_for, press, settle

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "replays" / "default-test.jsonl"
SCENE = SceneConfig()
SIZES = [(80, 24), (120, 40)]
FOOTER_WORDS = ("space run", "e episode", "a step", "m animate", "v view", "z zoom", "s save", "l load", "r reset", "o replay", "p play", "q quit")
STATIC_TEXT = ("#title", "#cursor", "#replay-cursor")


@pytest.fixture(scope="module")
def model() -> SceneModel:
    return SceneModel(SCENE)


def _words(text: str) -> list[str]:
    return text.split()


def region_text(screen: str, region) -> str:
    rows = screen.splitlines() + [""] * region.height
    return "\n".join(row[region.x : region.right] for row in rows[region.y : region.bottom])


def on_screen(widget) -> bool:
    """Shown: it and every panel around it displayed (a page not shown hides its panels)."""
    return all(getattr(w, "display", True) for w in widget.ancestors_with_self) and widget.content_region.width > 0


def cut_off(app) -> list[str]:
    """What some widget holds but the screen does not show, one line per problem."""
    shown = screen_text(app)
    problems = []
    for widget in app.screen.query(LinesWidget):
        if not on_screen(widget):
            continue
        width = widget.content_size.width
        lines = widget.current_lines()
        for line in lines:
            if len(line) > width:
                problems.append(f"{widget.id or type(widget).__name__}: {line.plain!r} is wider than {width}")
        if widget.id in ("heatmap", "replay-heatmap"):
            continue  # scrolls: only its width must fit
        visible = region_text(shown, widget.content_region)
        if _words(visible) != _words(plain(lines)):
            problems.append(f"{widget.id or type(widget).__name__}: shows {visible!r}, holds {plain(lines)!r}")
    for selector in STATIC_TEXT:
        for widget in app.screen.query(selector):
            if not on_screen(widget):
                continue
            text = widget.render().plain
            visible = region_text(shown, widget.content_region)
            if _words(visible) != _words(text):
                problems.append(f"{selector}: shows {visible!r}, holds {text!r}")
    scene = next(iter(app.screen.query(SceneView)), None)
    if scene is not None and on_screen(scene):
        width = scene.content_size.width
        want = [line.plain for group in status_lines(scene.scene, scene.frame, width) for line in wrap(group, width)]
        missing = [w for w in want if w not in scene.text.splitlines()]
        if missing:
            problems.append(f"scene status lines dropped: {missing}")
    return problems


async def pages(pilot):
    """Each page of panels in turn (one, where the terminal shows every panel), back to the first at the end."""
    screen = pilot.app.screen
    book = getattr(screen, "pages", None)
    n = len(book.pages) if book is not None and book.compact else 1
    for i in range(n):
        yield i
        if n > 1:
            await press(pilot, "tab")


def dashboard(tmp_path: Path, scene: SceneConfig, model: SceneModel) -> UarmApp:
    learn = LearnConfig(min_episodes=10**6, max_episodes=10**6)
    return UarmApp(DashboardContext(scene, learn, 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=model))


def training_app(tmp_path: Path, model: SceneModel) -> UarmApp:
    return dashboard(tmp_path, SCENE, model)


def replay_app():
    replay = load_replay(SHIPPED)
    return replay, UarmApp(DashboardContext(replay.scene, replay.learn, 0, replay_dir=SHIPPED.parent), replay=replay)


@pytest.fixture(scope="module")
def random_model() -> SceneModel:
    """The random-layout scene's model, shared as ``model`` is: the tests that train
    on it simulate each pair once (the screens drawn are what is checked, not the physics)."""
    from uarm_tui.sim.factory import scene_from_mapping, scene_model

    return scene_model(scene_from_mapping({"layout": {"object": "random"}}))


def random_scene_app(tmp_path: Path, model: SceneModel) -> UarmApp:
    return dashboard(tmp_path, model.scene, model)


async def train(pilot, episodes: int) -> None:
    """Episodes requested one by one (no stop notice), then the screen still."""
    screen = pilot.app.screen
    for _ in range(episodes):
        screen.session.step_episode()
    await wait_for(pilot, lambda: screen.frame.progress.episodes == episodes and not screen.session.busy, what=f"{episodes} episodes")


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@run_async
async def test_the_training_screen_shows_all_its_text(tmp_path, model, size):
    app = training_app(tmp_path, model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        screen = app.screen
        for _ in range(300):
            screen.session.step_episode()
        await wait_for(pilot, lambda: screen.history.count == 300 and not screen.session.busy, what="300 episodes")
        await wait_for(pilot, lambda: screen.frame.progress.episodes == 300, what="the last frame")
        async for _ in pages(pilot):
            assert cut_off(app) == []
        text = screen_text(app)
        for word in FOOTER_WORDS:  # every key's word is on screen (the footer, or the key bar when small)
            assert word in text, word
        assert "█ failure" in text  # the strip's legend is whole
        assert any(set(row.strip()) <= {"█"} and row.strip() for row in
                   region_text(text, screen.query_one("#strip").content_region).splitlines()[1:-1])  # its blocks show
        for _ in range(2):  # in the middle of an episode: the longest captions
            generation = screen.session.generation
            await press(pilot, "a")
            await wait_for(pilot, lambda: screen.session.generation == generation + 1, what="one action")
        assert screen.frame.in_episode or screen.history.count > 300
        async for _ in pages(pilot):
            assert cut_off(app) == []


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@run_async
async def test_the_play_screen_shows_all_its_text(tmp_path, model, size):
    from uarm_tui.ui.screens.play import PlayScreen

    app = training_app(tmp_path, model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        await press(pilot, "p")
        await wait_for(pilot, lambda: isinstance(app.screen, PlayScreen), what="the play screen")
        await press(pilot, *"ddddd", "enter", "e")
        await wait_for(pilot, lambda: len(app.screen.play.records) == 2, what="two actions")
        assert cut_off(app) == []
        text = screen_text(app)
        for word in ("move there", "higher", "lower", "engage", "release", "back"):
            assert word in text, word


async def check_every_position(pilot, app) -> None:
    """The pick-from map with every kind of mark drawn shows every position, its axes and legend
    (one app session serves this and the race: both train the same random scene first)."""
    scene = app.ctx.scene
    screen = app.screen
    measured = screen.frame.picks
    assert measured is not None and len(measured.marks) == 4
    # every kind of mark to show: layout 1 optimal, 2 succeeding, the others failing
    marks = tuple(dataclasses.replace(m, success=i < 2, optimal=i == 0) for i, m in enumerate(measured.marks))
    picks = dataclasses.replace(measured, marks=marks)
    screen.frame = dataclasses.replace(screen.frame, picks=picks)
    screen._update_heatmap()
    await settle(pilot)
    assert cut_off(app) == []
    text = panel_text(app, "heat-panel")
    (x0, x1), (y0, y1), _ = scene.ranges()
    for word in ("object positions", "bin positions", "layouts: greedy succeeds", "✓ optimal", "✕ fails",
                 *(_axis(y0 + j * scene.step) for j in range(scene.counts()[1])), _axis(x0), _axis(x1)):
        assert word in text, f"{word!r} missing from\n{text}"
    legend = next(line for line in text.splitlines() if "✓ optimal" in line)
    drawn = text.replace(legend, "")
    assert {mark: drawn.count(mark) for mark in expected_marks(picks)} == expected_marks(picks)


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@run_async
async def test_the_pick_from_map_shows_every_position_and_it_and_the_race_all_their_text(tmp_path, random_model, size):
    from uarm_tui.ui.screens.dialogs import RacePicker
    from uarm_tui.ui.screens.race import RaceScreen

    app = random_scene_app(tmp_path, random_model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        await train(pilot, 200)
        await press(pilot, "f")  # and the map the worker measured drawn
        async for _ in pages(pilot):
            assert cut_off(app) == []
        assert "pick-from map: not measured yet" not in screen_text(app)
        await check_every_position(pilot, app)
        await press(pilot, "c")
        await wait_for(pilot, lambda: isinstance(app.screen, RacePicker), what="the picker")
        await press(pilot, "enter")
        await wait_for(pilot, lambda: isinstance(app.screen, RaceScreen), what="the race")
        race = app.screen
        race.session.toggle()
        await wait_for(pilot, lambda: not race.session.busy, what="paused")  # and the race redrawn
        assert cut_off(app) == []
        text = screen_text(app)
        for word in ("space run", "esc back", "• qlearning", "• sarsa", "• dyna-q"):
            assert word in text, word


# --- every panel's essential content, for each scene, at both sizes -----------------------

SCENES = {"default": None, "fine": ROOT / "scenes" / "fine.toml", "wide": ROOT / "scenes" / "wide.toml"}


@pytest.fixture(scope="module")
def scene_models() -> dict:
    from uarm_tui.sim.factory import load_scene, scene_model

    out = {}
    for name, path in SCENES.items():
        scene = load_scene(path)
        out[name] = (scene, scene_model(scene))
    return out


def _axis(v: float) -> str:
    return f"{v:+.2f}".replace("0.", ".")


def panel_text(app, panel_id: str) -> str:
    return region_text(screen_text(app), app.screen.query_one(f"#{panel_id}").region)


def assert_scene_essentials(text: str, scene, layouts: bool) -> None:
    """Both views, the ends of every axis, the gripper, the status and the whole legend."""
    (x0, x1), (y0, y1), (z0, z1) = scene.ranges()
    for word in ("top view", "side view", "gripper (", *(_axis(v) for v in (y0, y1, z0, z1))):
        assert word in text, word
    for item in glyphs.legend_items(start=layouts):
        assert item in text, f"legend {item!r} missing from\n{text}"


def level_names(data) -> list[tuple[str, str]]:
    return [(p.title, p.title.replace("=0.", ".")) for p in data.panels]


def assert_heat_essentials(text: str, data) -> None:
    """Every level (by its full or short name) or, where they cannot all fit, a
    line naming those shown; the grip actions; the scale; the gripper's own cell."""
    from uarm_tui.ui.models.heatmap_model import COMPASS

    if data.shape == COMPASS:
        words = ["+y ↑", "-x ←", "→ +x", "-y ↓", "up", "down"]
    else:
        missing = [full for full, short in level_names(data) if full not in text and short not in text]
        assert not missing or "levels " in text, f"levels {missing} not shown, and no word of it in\n{text}"
        words = []
        if data.current is not None and not missing:
            words.append("@")
    words += [c.label for c in data.extras] + ["scale"]
    for word in words:
        assert word in text, f"{word!r} missing from\n{text}"


def chart_rows(text: str, title: str) -> int:
    """The plot rows (those with a y axis mark) under a chart's title, up to the next title."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if title in line)
    rows = 0
    for line in lines[start + 1 :]:
        if "┤" in line or "┼" in line:
            rows += 1
        elif "└" not in line:
            break
    return rows


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("name", list(SCENES))
@run_async
async def test_every_panel_shows_its_essentials(tmp_path, scene_models, name, size):
    scene, model = scene_models[name]
    app = dashboard(tmp_path, scene, model)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        screen = app.screen
        await train(pilot, 40)
        layouts = screen.frame.scene.layout is not None
        seen = set()
        async for _ in pages(pilot):
            assert cut_off(app) == []
            shown = {p for p in ("scene-panel", "metrics-panel", "heat-panel", "charts-panel") if on_screen(screen.query_one(f"#{p}"))}
            seen |= shown
            if "scene-panel" in shown:
                assert_scene_essentials(panel_text(app, "scene-panel"), scene, layouts)
            if "metrics-panel" in shown:
                text = panel_text(app, "metrics-panel")
                assert "episode" in text and "successes" in text and "█ failure" in text
            if "heat-panel" in shown:
                assert_heat_essentials(panel_text(app, "heat-panel"), screen.heatmap_data())
            if "charts-panel" in shown:
                text = panel_text(app, "charts-panel")
                for title in ("reward per episode", "actions per episode", "success rate"):
                    assert chart_rows(text, title) >= 3, f"{title}: its level cannot be read in\n{text}"
                assert "distance to Q*" in text
        assert seen == {"scene-panel", "metrics-panel", "heat-panel", "charts-panel"}  # every panel on some page
        await press(pilot, "v")  # the position view: every level, the gripper's cell, the scale
        assert screen.heatmap_data().view == "positions"
        assert cut_off(app) == []
        text = panel_text(app, "heat-panel")
        assert_heat_essentials(text, screen.heatmap_data())
        if name != "fine":  # 15 levels of 13 x 7 cells cannot all fit; default and wide must
            assert "levels " not in text and "@" in text


def expected_marks(picks) -> dict[str, int]:
    """How many positions each mark stands for, counted from the layouts themselves."""
    out = {"✓": 0, "+": 0, "!": 0, "✕": 0}
    for groups in (picks.by_object(), picks.by_bin()):
        for marks in groups.values():
            ok = [m.success for m in marks]
            mark = "✓" if all(m.optimal for m in marks) else "+" if all(ok) else "✕" if not any(ok) else "!"
            out[mark] += 1
    return out


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@run_async
async def test_the_replay_screen_shows_all_its_text_and_every_q_value(size):
    replay, app = replay_app()
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        screen = app.screen
        for k in (2, 3, len(replay.steps)):  # step 2 engages: its row must show
            await press(pilot, "home", *["right"] * k)
            await wait_for(pilot, lambda: not screen.animating, what="still")
            seen = set()
            async for _ in pages(pilot):
                assert cut_off(app) == []
                for panel in ("replay-scene-panel", "step-panel", "replay-heat-panel"):
                    if on_screen(screen.query_one(f"#{panel}")):
                        seen.add(panel)
                if on_screen(screen.query_one("#replay-scene-panel")):
                    assert_scene_essentials(panel_text(app, "replay-scene-panel"), replay.scene, screen.start_layout is not None)
                if on_screen(screen.query_one("#step-panel")):
                    text = panel_text(app, "step-panel")
                    for word in ("position", "action", "chosen by", "reward", "rule", "return", "steps"):
                        assert word in text, word
                if on_screen(screen.query_one("#replay-heat-panel")):
                    text = panel_text(app, "replay-heat-panel")
                    assert_heat_essentials(text, screen.heatmap_data())
                    assert f"choosing step {k}" in text and "cursor:" in text
            assert seen == {"replay-scene-panel", "step-panel", "replay-heat-panel"}
            text = screen_text(app)
            assert f"replay {SHIPPED.name}" in text and "success, return +12 in 5 actions" in text
            for word in ("back", "forward", "play/pause", "slower", "faster", "open"):
                assert word in text, word
