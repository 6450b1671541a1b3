"""A panel that is handed every frame and every change of the episodes, and redraws itself
when what it reads changed, at its own rate (the training screen's four panels)."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, Protocol

from uarm_tui.ui.widgets.panel import Panel

if TYPE_CHECKING:
    from uarm_tui.ui.models.history import EpisodeHistory
    from uarm_tui.ui.models.live_frame import LiveFrame

UI_HZ = 10  # ticks a second: the metrics and the scene at most this often
HEAVY_EVERY = 3  # heavy panels (charts, heatmap) every 3rd tick while training at full speed


class Pace(Protocol):
    """How training goes, which sets a panel's rate (the session answers it)."""

    @property
    def running(self) -> bool: ...

    @property
    def animated(self) -> bool: ...


def full_speed(pace: Pace) -> bool:
    return pace.running and not pace.animated


class LivePanel(Panel):
    """Takes what arrives (:meth:`take`, :meth:`take_history`) and marks itself stale when
    it reads it; :meth:`refresh_if_stale` (the screen's timer) redraws a stale panel, a
    heavy one at full speed only every ``HEAVY_EVERY`` ticks so the worker keeps the CPU.
    While training rests or steps, a frame is drawn as soon as it is taken."""

    HEAVY: ClassVar[bool] = False
    READS_EPISODES: ClassVar[bool] = True  # stale when the episodes change

    def __init__(self, pace: Pace, frame: "LiveFrame", history: "EpisodeHistory | None" = None, *, title: str = "", **kwargs) -> None:
        super().__init__(title=title, **kwargs)
        self.pace = pace
        self.frame = frame
        self.history = history
        self.stale = False
        self._ticks = 0

    # --- what arrives ----------------------------------------------------------------
    def take(self, frame: "LiveFrame") -> None:
        before, self.frame = self.frame, frame
        if self.reads_changed(before, frame):
            self.stale = True
        if self.draws_at_once(frame):
            self.refresh_if_stale(force=True)

    def take_history(self, history: "EpisodeHistory") -> None:
        """The episodes changed: a batch was added to ``history``, or it is another one."""
        self.history = history
        if self.READS_EPISODES:
            self.stale = True

    # --- when -------------------------------------------------------------------------
    def refresh_if_stale(self, force: bool = False) -> None:
        """One tick; ``force``: now, whatever the rate (a key, a result the user waits for)."""
        self._ticks += 1
        if self.stale and (force or self.due(self.HEAVY)):
            self.stale = False
            self.draw()

    def due(self, heavy: bool) -> bool:
        return not heavy or not full_speed(self.pace) or self._ticks % HEAVY_EVERY == 0

    def reads_changed(self, before: "LiveFrame", frame: "LiveFrame") -> bool:
        """Whether ``frame`` changes what this panel shows (default: any new frame does)."""
        return True

    def draws_at_once(self, frame: "LiveFrame") -> bool:
        """Stepping, or resting: draw now (a frame in an episode, or any while paused)."""
        return not full_speed(self.pace) and (frame.in_episode or not self.pace.running)

    # --- what -------------------------------------------------------------------------
    def draw(self) -> None:
        """Redraw from ``self.frame`` (and ``self.history``) now."""
        raise NotImplementedError
