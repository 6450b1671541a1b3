"""Every screen's keys are seen whole: Textual's one-line footer where it fits, the
wrapped key bar where it would cut a key off (``keybar.footer_fits``), checked
against Textual's own footer drawn at the widths where the choice flips."""

from __future__ import annotations

import pytest
from textual.app import App
from textual.widgets import Footer

from uarm_tui.ui.screens.play import PlayScreen
from uarm_tui.ui.screens.race import RaceScreen
from uarm_tui.ui.screens.replay import ReplayScreen
from uarm_tui.ui.screens.training import TrainingScreen
from uarm_tui.ui.widgets.keybar import footer_fits, key_phrases

from ui_helpers import run_async, screen_text, press, settle, wait_for

SCREENS = [TrainingScreen, PlayScreen, ReplayScreen, RaceScreen]


def footer_app(bindings) -> App:
    class Keys(App):
        BINDINGS = list(bindings)

        def compose(self):
            yield Footer()

    return Keys()


async def footer_line(bindings, width: int) -> tuple[str, list[tuple[str, str]]]:
    app = footer_app(bindings)
    async with app.run_test(size=(width, 3)) as pilot:
        # a loaded machine may need more than one round of messages before the footer has drawn its keys
        await wait_for(pilot, lambda: screen_text(app).splitlines()[-1].strip(), what="the footer's keys")
        return screen_text(app).splitlines()[-1], key_phrases(app, list(bindings))


@pytest.mark.parametrize("screen", SCREENS, ids=lambda s: s.__name__)
@run_async
async def test_the_footer_is_chosen_exactly_where_textual_draws_every_key_whole(screen):
    bindings = type.__getattribute__(screen, "BINDINGS")
    _, pairs = await footer_line(bindings, 200)
    least = next(w for w in range(20, 300) if footer_fits(pairs, w))  # the narrowest width given the footer
    for width, fits in ((least, True), (least - 1, False)):
        line, _ = await footer_line(bindings, width)
        whole = all(f"{key} {what}" in line for key, what in pairs)
        assert whole == fits, (screen.__name__, width, line)


@run_async
async def test_the_play_screen_at_80x24_shows_every_key(tmp_path):
    from uarm_tui.learn.config import LearnConfig
    from uarm_tui.sim.config import SceneConfig
    from uarm_tui.sim.model import SceneModel
    from uarm_tui.ui.app import UarmApp
    from uarm_tui.ui.models.context import DashboardContext

    app = UarmApp(DashboardContext(SceneConfig(), LearnConfig(), 0, table_dir=tmp_path / "t", replay_dir=tmp_path / "r", model=SceneModel(SceneConfig())))
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot)
        await press(pilot, "p")
        await wait_for(pilot, lambda: isinstance(app.screen, PlayScreen), what="the play screen")
        text = screen_text(app)
        for key, what in key_phrases(app, PlayScreen.BINDINGS)[:-1]:  # the key bar leaves the palette to ?
            assert f"{key} {what}" in text, (key, what, text[-400:])
