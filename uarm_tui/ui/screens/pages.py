"""Small terminals: one page of panels at a time, ``tab`` turns the page.

Below the compact size (see :mod:`uarm_tui.ui.screens.sizing`) four panels in
a grid leave each too little room to show what it is for (a Q-table of titles
and a cursor line). There, a screen shows one page of panels, each with the
whole body, and the page's last panel's border title says which page this is and
what ``tab`` shows next. Larger terminals show every panel and no hint.
"""

from __future__ import annotations

import dataclasses

from textual.geometry import Size
from textual.screen import Screen


@dataclasses.dataclass(frozen=True)
class Page:
    name: str
    label: str  # what the hint calls it: "tab ▸ Q-table"
    panels: tuple[str, ...]  # panel ids, left to right


class Pages:
    """The pages of one screen's panels, and the titles of those panels."""

    def __init__(self, screen: Screen, pages: tuple[Page, ...], titles: dict[str, str]) -> None:
        self.screen = screen
        self.pages = pages
        self.titles = dict(titles)
        self.current = 0

    @property
    def compact(self) -> bool:
        return self.screen.has_class("-compact")

    def resized(self, size: Size) -> None:
        self._apply()

    def turn(self) -> None:
        self.current = (self.current + 1) % len(self.pages)
        self._apply()

    def show(self, name: str) -> None:
        """The page with this name (a key that changes what a panel shows shows that panel)."""
        self.current = next(i for i, p in enumerate(self.pages) if p.name == name)
        self._apply()

    def show_panel(self, panel: str) -> None:
        """The page holding this panel (the zoom key maximises a panel: it must be on the page shown)."""
        self.show(next(p.name for p in self.pages if panel in p.panels))

    def title(self, panel: str, text: str) -> None:
        if self.titles.get(panel) != text:
            self.titles[panel] = text
            self._retitle()

    def hint(self) -> str:
        if not self.compact:
            return ""
        following = self.pages[(self.current + 1) % len(self.pages)]
        return f"{self.current + 1}/{len(self.pages)} · tab ▸ {following.label}"

    def _apply(self) -> None:
        page = self.pages[self.current]
        for p in self.pages:
            for panel_id in p.panels:
                panel = self.screen.query_one(f"#{panel_id}")
                panel.display = not self.compact or panel_id in page.panels
                panel.set_class(len(p.panels) == 1, "-alone")
        self._retitle()

    def _retitle(self) -> None:
        page = self.pages[self.current]
        hint = self.hint()
        for p in self.pages:
            for panel_id in p.panels:
                title = self.titles.get(panel_id)
                if title is None:
                    continue
                last = hint and panel_id == page.panels[-1]
                self.screen.query_one(f"#{panel_id}").border_title = f"{title} · {hint}" if last else title
