"""Every panel's text fits at 80x24 and at 120x40: nothing a widget means to show
is cut off at its edge, the keys are all visible, and the scene keeps its status
lines. Checked against the picture itself (Textual's public screenshot, read back
as text), for the training screen between episodes and in the middle of one,
and for the replay screen."""

from __future__ import annotations

from pathlib import Path

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.replay.format import load_replay
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.model import SceneModel
from uarm_tui.ui.app import UarmApp
from uarm_tui.ui.models.context import DashboardContext
from uarm_tui.ui.widgets.lines import LinesWidget, plain, wrap
from uarm_tui.ui.widgets.scene_view import SceneView, status_lines

from ui_helpers import run_async, screen_text, wait_for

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


def cut_off(app) -> list[str]:
    """What some widget holds but the screen does not show, one line per problem."""
    shown = screen_text(app)
    problems = []
    for widget in app.screen.query(LinesWidget):
        if not widget.display or widget.content_region.width == 0:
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
            if not widget.display:
                continue
            text = widget.render().plain
            visible = region_text(shown, widget.content_region)
            if _words(visible) != _words(text):
                problems.append(f"{selector}: shows {visible!r}, holds {text!r}")
    scene = next(iter(app.screen.query(SceneView)), None)
    if scene is not None:
        width = scene.content_size.width
        want = [line.plain for group in status_lines(scene.scene, scene.frame, width) for line in wrap(group, width)]
        missing = [w for w in want if w not in scene.text.splitlines()]
        if missing:
            problems.append(f"scene status lines dropped: {missing}")
    return problems


def training_app(tmp_path: Path, model: SceneModel) -> UarmApp:
    learn = LearnConfig(min_episodes=10**6, max_episodes=10**6)
    return UarmApp(DashboardContext(SCENE, learn, 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=model))


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@run_async
async def test_the_training_screen_shows_all_its_text(tmp_path, model, size):
    app = training_app(tmp_path, model)
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        screen = app.screen
        for _ in range(300):
            screen.session.step_episode()
        await wait_for(pilot, lambda: screen.history.count == 300 and not screen.session.busy, what="300 episodes")
        await wait_for(pilot, lambda: screen.frame.progress.episodes == 300, what="the last frame")
        assert cut_off(app) == []
        text = screen_text(app)
        for word in FOOTER_WORDS:  # every key's word is on screen (the footer, or the key bar when small)
            assert word in text, word
        assert "█ failure" in text  # the strip's legend is whole
        assert any(set(row.strip()) <= {"█"} and row.strip() for row in
                   region_text(text, screen.query_one("#strip").content_region).splitlines()[1:-1])  # its blocks show
        for _ in range(2):  # in the middle of an episode: the longest captions
            generation = screen.session.generation
            await pilot.press("a")
            await wait_for(pilot, lambda: screen.session.generation == generation + 1, what="one action")
        assert screen.frame.in_episode or screen.history.count > 300
        assert cut_off(app) == []


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@run_async
async def test_the_replay_screen_shows_all_its_text(size):
    replay = load_replay(SHIPPED)
    app = UarmApp(DashboardContext(replay.scene, replay.learn, 0, replay_dir=SHIPPED.parent), replay=replay)
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        for keys in (("end", "left", "left"), ("end",)):
            await pilot.press(*keys)
            await wait_for(pilot, lambda: not app.screen.animating, what="still")
            assert cut_off(app) == []
            text = screen_text(app)
            assert f"replay {SHIPPED.name}" in text and "success, return +12 in 5 actions" in text
            for word in ("back", "forward", "play/pause", "slower", "faster", "open"):
                assert word in text, word


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@run_async
async def test_the_play_screen_shows_all_its_text(tmp_path, model, size):
    from uarm_tui.ui.screens.play import PlayScreen

    app = training_app(tmp_path, model)
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        await pilot.press("p")
        await wait_for(pilot, lambda: isinstance(app.screen, PlayScreen), what="the play screen")
        await pilot.press(*"ddddd", "enter", "e")
        await wait_for(pilot, lambda: len(app.screen.play.records) == 2, what="two actions")
        assert cut_off(app) == []
        text = screen_text(app)
        for word in ("move there", "higher", "lower", "engage", "release", "back"):
            assert word in text, word


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@run_async
async def test_the_pick_from_map_and_the_race_show_all_their_text(tmp_path, size):
    from uarm_tui.sim.factory import scene_from_mapping, scene_model
    from uarm_tui.ui.screens.dialogs import RacePicker
    from uarm_tui.ui.screens.race import RaceScreen

    scene = scene_from_mapping({"layout": {"object": "random"}})
    learn = LearnConfig(min_episodes=10**6, max_episodes=10**6)
    app = UarmApp(DashboardContext(scene, learn, 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=scene_model(scene)))
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        screen = app.screen
        for _ in range(200):
            screen.session.step_episode()
        await wait_for(pilot, lambda: screen.frame.progress.episodes == 200 and not screen.session.busy, what="200 episodes")
        await pilot.press("f")
        await pilot.pause(0.2)
        assert cut_off(app) == []
        assert "pick-from map: not measured yet" not in screen_text(app)
        await pilot.press("c")
        await wait_for(pilot, lambda: isinstance(app.screen, RacePicker), what="the picker")
        await pilot.press("enter")
        await wait_for(pilot, lambda: isinstance(app.screen, RaceScreen), what="the race")
        race = app.screen
        race.session.toggle()
        await wait_for(pilot, lambda: not race.session.busy, what="paused")
        await pilot.pause(0.3)
        assert cut_off(app) == []
        text = screen_text(app)
        for word in ("space run", "esc back", "• qlearning", "• sarsa", "• dyna-q"):
            assert word in text, word
