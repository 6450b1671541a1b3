"""The training session: a :class:`~uarm_tui.learn.run.TrainingRun` (the same run object
``train`` uses) driven by a worker thread, commanded from the UI thread (docs/dashboard.md, "The session").
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from uarm_tui.errors import UarmError
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import Progress, RunState
from uarm_tui.learn.session_history import SessionHistory
from uarm_tui.learn.stopping import MAX_EPISODES, STOP_RULE
from uarm_tui.learn.values import LearnedValues
from uarm_tui.numbers import count
from uarm_tui.ui.models.commanded import Commanded
from uarm_tui.ui.models.frames import SceneFrame, caption_of, move_frames, snapshot_of, start_snapshot
from uarm_tui.ui.models.heatmap_model import HeatViews, heat_views
from uarm_tui.ui.models.history import EpisodeSummary
from uarm_tui.ui.models.layout_models import LayoutModels, drawn
from uarm_tui.ui.models.live_frame import LiveFrame, after_batch, episode_caption, layout_now, ready_frame, start_of
from uarm_tui.ui.models.pace import DEFAULT_PACE
from uarm_tui.ui.models.session_measures import DISTANCE_EVERY, DISTANCE_KEPT, MAP_INTERVAL, Measures  # noqa: F401  (their old home: the race and tests read them here)
from uarm_tui.ui.models.session_commands import KEEPS_THE_EPISODE, Aborted, Ask, Command, Publisher, Replace, Save
from uarm_tui.ui.models.table_files import save_new_table

if TYPE_CHECKING:
    from uarm_tui.sim.factory import PickPlaceEnv

FRAMES_PER_MOVE = 8
HEAT_INTERVAL = 0.2  # s: at full speed, the heatmap's numbers at most this often (the screen draws them every 0.3 s)


class TrainingSession(Measures, Commanded):
    """A run trained on a worker thread; the UI thread only sets flags and queues commands."""

    def __init__(
        self,
        env: "PickPlaceEnv",
        state: RunState,
        frame_hz: float = 15.0,
        source: Path | None = None,
        measure_qstar: bool = False,
    ) -> None:
        self.env = env
        self._models = LayoutModels(env)  # a drawn layout's own model, for its frames' heatmaps
        self.measure_qstar = measure_qstar
        self.frame_interval = 1.0 / frame_hz
        Commanded.__init__(self)
        self.running = False
        self.animated = False
        self.pace = DEFAULT_PACE
        self._want_episodes = 0
        self._want_actions = 0
        self._commands: deque[Command] = deque()
        self._closing = False
        self._in_episode = False
        self._boundary: tuple[LearnedValues, Progress, int] | None = None
        self.publisher: Publisher | None = None
        self._stop_words: str | None = None  # why training just paused, said after the episodes it follows
        self.files: SessionHistory | None = None
        self._install(state, source)

    # --- state -------------------------------------------------------------------
    def _install(self, state: RunState, source: Path | None = None) -> None:
        """Switch to ``state`` (a new run, built first: if it is refused, the old one stays)."""
        old = getattr(self, "run_", None)
        optima = old.solved_optima if old is not None else None  # same scene: reuse the solved optima
        run = TrainingRun(self.env, state, optima=optima)
        if old is not None:
            old.close()  # its actor processes, if any
        self.learn, self.seed, self.learner_name = state.learn, state.seed, state.learner_name
        self.run_ = run
        if self.files is not None:
            self.files.close()
        done = self.run_.progress.episodes
        # the table's CSV and log so far, continued by each episode (with an actor column if actors play them)
        self.files = SessionHistory(source, done, actor_column=state.learn.actors > 1)
        self.run_.observe(self.files)
        if not self.watchable:  # actors play the episodes: nothing to watch move by move
            self._set(animated=False, _want_actions=0)
        self.rule_armed = state.stop_reason != STOP_RULE  # once met, the stopping rule no longer pauses
        self._start_measures()
        self._heat: tuple[HeatViews, int] | None = None  # the last frame's heatmap, and its observation
        self._heat_at = 0.0
        self.generation = 0  # learning updates (actions) applied since install
        self.saved_generation = 0

    @property
    def unsaved(self) -> bool:
        """Has the table learnt anything since it was loaded, reset or saved?"""
        return self.generation != self.saved_generation

    @property
    def progress(self) -> Progress:
        return self.run_.progress

    @property
    def watchable(self) -> bool:
        """Can episodes be watched move by move (animated mode, single actions)? Not
        when parallel actors play them: their moves happen in other processes."""
        return self.run_.actor_stats is None

    def actor_counts(self) -> tuple[int, ...]:
        """The episodes each actor has contributed to this run (empty: a serial run)."""
        stats = self.run_.actor_stats
        return () if stats is None else tuple(stats.per_actor)

    # --- commands from the UI thread (never block) -------------------------------
    def start(self) -> None:
        self._set(running=True)

    def pause(self) -> None:
        self._set(running=False, _want_episodes=0, _want_actions=0)

    def toggle(self) -> bool:
        (self.pause if self.running else self.start)()
        return self.running

    def step_episode(self) -> None:
        with self._cond:
            self._want_episodes += 1
            self._cond.notify_all()

    def step_action(self) -> None:
        if not self.watchable:
            return
        with self._cond:
            self._want_actions += 1
            self._cond.notify_all()

    def set_animated(self, animated: bool) -> None:
        self._set(animated=animated and self.watchable)

    def set_pace(self, pace: float) -> None:
        self._set(pace=pace)

    def save(self, directory: Path) -> None:
        """Queue a save (table, CSV, log) to a new name in ``directory``; the
        publisher reports ``saved(path)`` or ``failed(text)``."""
        self._queue(Save(directory))

    def replace(self, text: str, state: RunState | None = None, source: Path | None = None) -> None:
        """Queue a switch to another run state (``None``: empty values, the same
        settings, seed and agent); a loaded table's (``RunState.resume``) brings its
        own settings, seed, agent, run history and (from ``source``, its file) episode
        CSV and log, so training continues it exactly."""
        self._queue(Replace(state, text, source))

    def ask(self, question: Callable[[TrainingRun], Any], answer: Callable[[Any], None]) -> None:
        """Queue a question about the run (``question(run)``, run on the worker
        between actions; it must not change anything); ``answer`` receives the result."""
        self._queue(Ask(question, answer))

    def _queue(self, cmd: Command) -> None:
        with self._cond:
            self._commands.append(cmd)
            self._cond.notify_all()

    def close(self) -> None:
        self._set(_closing=True, running=False)

    @property
    def busy(self) -> bool:
        """Is there still work queued (commands or requested steps)?"""
        return bool(self._commands or self._want_actions or self._want_episodes)

    # --- the worker thread ---------------------------------------------------------
    def run(self, publisher: Publisher) -> None:
        """The worker's body: returns after :meth:`close`."""
        self.publisher = publisher
        try:
            self._serve()
        finally:
            self.run_.close()  # the actor processes, if any, end with the worker

    def _serve(self) -> None:
        self._publish_between(ready_frame(self.env, "ready"))
        while True:
            with self._cond:
                while not (self._closing or self._commands or self._demand()):
                    self._cond.wait()
                commands = self._take_commands()
                closing = self._closing
            if closing:  # a save queued with the quit still happens (and a question is answered)
                for cmd in commands:
                    if isinstance(cmd, KEEPS_THE_EPISODE):
                        self._execute(cmd)
                return
            if commands:
                for cmd in commands:
                    self._execute(cmd)
                continue
            if self._at_limit():
                continue
            try:
                if self.animated or self._want_actions:
                    self._gated_episode()
                else:
                    self._fast_batch()
            except Aborted:
                pass

    def _demand(self) -> bool:
        return self.running or self._want_episodes > 0 or self._want_actions > 0

    def _take_commands(self) -> list[Command]:
        out = list(self._commands)
        self._commands.clear()
        return out

    def _execute(self, cmd: Command) -> None:
        assert self.publisher is not None
        if isinstance(cmd, Ask):
            cmd.answer(cmd.question(self.run_))
        elif isinstance(cmd, Save):
            if self._boundary is None:
                self.run_.flush()  # between episodes: a deferred last update belongs in the table
            values, progress, gen = self._boundary or (self.run_.values, dataclasses.replace(self.progress), self.generation)
            try:
                path = save_new_table(cmd.directory, self.run_, self.files, values, progress)
            except UarmError as exc:
                self.publisher.failed(str(exc))
                return
            self.saved_generation = gen
            self.publisher.saved(path)
        else:
            try:
                self._install(cmd.state or RunState(self.learn, self.seed, self.learner_name), cmd.source)
            except UarmError as exc:  # e.g. a learner that actors cannot play for: the run so far stays
                self.publisher.failed(str(exc))
                return
            self.publisher.replaced(cmd.text)
            self._publish_between(ready_frame(self.env, cmd.text))

    def _pause_with(self, text: str, done: bool = False, now: bool = True) -> None:
        """Pause training and say why; ``done``: nothing more can be played (its actors stop).
        ``now`` False: the words wait for :meth:`_say_stop`, after the episodes they follow."""
        self.pause()
        if done:
            self.run_.close()
        self._stop_words = text
        if now:
            self._say_stop()

    def _say_stop(self) -> None:
        """Publish why training paused, if it just did."""
        text, self._stop_words = self._stop_words, None
        if text is not None:
            assert self.publisher is not None
            self.publisher.stopped(text)

    def _at_limit(self) -> bool:
        if self.run_.at_limit() != MAX_EPISODES:
            return False
        self._pause_with(f"max_episodes ({count(self.learn.max_episodes)}) reached; raise it in the config to go on", done=True)
        return True

    def _after_episode(self, r: Any, stop: str | None) -> bool:
        """The run's stop decision pauses training: the stopping rule once (space
        trains on), ``max_episodes`` always."""
        if stop == STOP_RULE:
            self.rule_armed = False
            self._pause_with(f"stopping rule met at episode {count(r.episode)}; space trains on", now=False)
            return True
        if stop == MAX_EPISODES:
            self._pause_with(f"max_episodes ({count(self.learn.max_episodes)}) reached", done=True, now=False)
            return True
        return False

    def _consume_episode_request(self) -> None:
        if self._want_episodes:
            with self._cond:
                self._want_episodes = max(0, self._want_episodes - 1)

    def _fast_batch(self) -> None:
        """Episodes back to back for one frame interval, then one batch and one frame."""
        assert self.publisher is not None
        deadline = time.perf_counter() + self.frame_interval
        batch: list[EpisodeSummary] = []
        while True:
            r, stop = self.run_.run_one(rule=self.rule_armed)
            self.generation += 1
            batch.append(EpisodeSummary.of(r))
            self._count_drawn(r)
            self._sample_distance(r.episode)
            self._consume_episode_request()
            if self._after_episode(r, stop):
                break
            if (
                not self._demand()
                or self.animated
                or self._want_actions
                or self._commands
                or self._closing
                or time.perf_counter() >= deadline
            ):
                break
        # the frame is built before the batch goes out (its heatmap and map take long with
        # dqn): the metrics' counts and the last episode then arrive together, never apart
        frame = self._between(after_batch(self.env, batch[-1]), full_speed=True)
        self.publisher.episodes(tuple(batch))
        self.publisher.frame(frame)
        self._say_stop()  # after the episodes it follows

    def _gated_episode(self) -> None:
        """One episode whose every action is drawn and may wait for the user."""
        assert self.publisher is not None
        run = self.run_
        k = run.progress.episodes + 1
        self._boundary = (run.values.copy(), dataclasses.replace(run.progress), self.generation)
        self._in_episode = True
        before: list[Any] = [None]

        def on_step(rec: Any) -> None:
            self.generation += 1
            if before[0] is None:  # the env has drawn this episode's layout by now
                before[0] = start_snapshot(self.env.scene, layout_now(self.env))
            self._draw_step(before[0], rec, k)
            before[0] = snapshot_of(rec)
            self._gate()

        try:
            r, stop = self.run_.run_one(on_step=on_step, rule=self.rule_armed)
        finally:
            self._in_episode = False
            self._boundary = None
        self._consume_episode_request()
        self._count_drawn(r)
        self._sample_distance(r.episode)
        summary = EpisodeSummary.of(r)
        self._after_episode(r, stop)
        last = before[0] or start_snapshot(self.env.scene, layout_now(self.env))
        frame = self._between(SceneFrame(last, caption=episode_caption(summary), layout=layout_now(self.env)))
        self.publisher.episodes((summary,))  # with its frame (see _fast_batch)
        self.publisher.frame(frame)
        self._say_stop()

    def _draw_step(self, before: Any, rec: Any, episode: int) -> None:
        caption = f"episode {count(episode)}, " + caption_of(rec)
        layout = layout_now(self.env)
        frames = [dataclasses.replace(f, layout=layout) for f in move_frames(before, rec, FRAMES_PER_MOVE if self.animated else 1, caption)]
        if self.animated:
            pause = self.pace / len(frames) if rec.path else self.pace / 2
            for f in frames[:-1]:
                if not self._demand() or self._closing:
                    break  # paused mid-move: jump to the outcome
                self._publish_step(f, rec)
                self._sleep(pause)
            self._publish_step(frames[-1], rec)
            if self._demand() and self.running:
                self._sleep(pause)
        else:
            self._publish_step(frames[-1], rec)

    def _sleep(self, seconds: float) -> None:
        """Wait, but wake at once for a pause, a command or quitting."""
        with self._cond:
            self._cond.wait(timeout=seconds)

    def _gate(self) -> None:
        """After an action: go on if wanted; run saves; abort for a reset, a load or quit."""
        with self._cond:
            if self._want_actions:
                self._want_actions -= 1  # the action just taken was the one requested
        while True:
            with self._cond:
                while not (self._closing or self._commands or self._demand()):
                    self._cond.wait()
                saves = [c for c in self._commands if isinstance(c, KEEPS_THE_EPISODE)]  # these keep the episode
                for c in saves:
                    self._commands.remove(c)
                abort = self._closing or bool(self._commands)
                go = self._demand()
            for cmd in saves:  # before any abort: the boundary table is still at hand
                self._execute(cmd)
            if abort:
                raise Aborted
            if go and not saves:
                return

    # --- frames ----------------------------------------------------------------------
    def _publish_step(self, frame: SceneFrame, rec: Any) -> None:
        """The frame after step ``rec``; the heatmap shows the state the env is in now
        (its state code: ``rec.next_obs`` is an observation, which in an egocentric
        scene is not a state code), or the start once the episode is over."""
        assert self.publisher is not None
        state = self.env.state  # on the worker, between this step and the next: the state after ``rec``
        if state.terminal:
            code, title = start_of(self.env, frame.layout, self._models), "start (episode over)"
        else:  # a drawn layout's state: a code of its own model
            code, title = self._models.of(frame.layout)[0].codec.encode(state), f"after step {rec.index}"
        self.publisher.frame(self._frame(frame, code, title, rec.action, True))

    def _publish_between(self, frame: SceneFrame, full_speed: bool = False) -> None:
        assert self.publisher is not None
        self.publisher.frame(self._between(frame, full_speed))

    def _between(self, frame: SceneFrame, full_speed: bool = False) -> LiveFrame:
        """The frame between episodes. ``full_speed``: between two batches, where the last
        heatmap may be reused (at most HEAT_INTERVAL old); both it and the map are exact
        whenever training rests."""
        rests = not self._demand()
        self._refresh_map(force=rests)
        return self.between_frame(frame, fresh=rests or not full_speed or self.animated)

    def between_frame(self, frame: SceneFrame, fresh: bool = True) -> LiveFrame:
        """The frame between episodes (the start state the next one faces). Only
        from the worker, or before it started: it reads the table. ``fresh`` False:
        the heatmap of a frame less than HEAT_INTERVAL ago may be reused."""
        if frame.layout is None:
            return self._frame(frame, self.env.start_obs, "next episode's start", None, False, fresh)
        k = frame.layout["index"]  # random layouts: the next one is drawn at reset, so the last episode's
        title = "the last drawn layout's start" if drawn(frame.layout) else f"layout {k}'s start"
        if self.env.scene.layout.uniform and not drawn(frame.layout):
            title = f"check layout {k}'s start"
        return self._frame(frame, start_of(self.env, frame.layout, self._models), title, None, False, fresh)

    def _frame(self, scene: SceneFrame, code: int, title: str, chosen: int | None, in_episode: bool, fresh: bool = True) -> LiveFrame:
        """``code`` is a state code; the heatmap reads the values at ``env.observe(code)``."""
        p = self.progress
        eps = self.run_.next_epsilon()  # the running (or next) episode's
        values = self.run_.values
        heat, q_obs = self._heat_of(code, title, fresh, scene.layout)
        return LiveFrame(
            scene, heat, len(values), q_obs, chosen, dataclasses.replace(p), eps, in_episode,
            self._picks, tuple(self._distances), self.qstar_note(), self.actor_counts(),
        )

    def _heat_of(self, code: int, title: str, fresh: bool, layout: Any = None) -> tuple[HeatViews, int]:
        """The heatmap's numbers (the costliest part of a frame) and the observation
        they show; not ``fresh``: the last ones, if built less than HEAT_INTERVAL ago.
        ``code`` is a state code of ``layout``'s model (a drawn layout's own)."""
        now = time.perf_counter()
        if fresh or self._heat is None or now - self._heat_at >= HEAT_INTERVAL:
            env = self.env
            model, observe = self._models.of(layout)
            views = heat_views(env.lattice, model.codec, self.run_.values, code, title, observe, env.view, standing=model.standing_xy)
            self._heat = (views, observe(code))
            self._heat_at = now
        return self._heat

