"""Choosing which training episodes become replays, and saving them under telling names
(docs/architecture.md, "A run's files").
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from uarm_tui.atomic import ensure_dir
from uarm_tui.errors import UarmError
from uarm_tui.learn.agents import DEFAULT_LEARNER
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import RECORD_IF_SUCCESS, EpisodeResult
from uarm_tui.replay.format import SUFFIX, TAGS, ReplayExistsError, make_header, save_replay
from uarm_tui.sim.config import SceneConfig

if TYPE_CHECKING:
    from uarm_tui.learn.run import TrainingRun

MAX_NAME_ATTEMPTS = 10_000


def replay_stem(seed: int, episode: int, tag: str, agent: str = DEFAULT_LEARNER, name: str | None = None) -> str:
    """``seed0-ep01234-first-success``, or ``sarsa-seed0-...`` for another agent, or
    ``NAME-ep01234-...`` for a run named NAME. Episode numbers past 99,999 get more
    digits; listings sort them numerically."""
    who = "" if agent == DEFAULT_LEARNER else f"{agent}-"
    return f"{name or f'{who}seed{seed}'}-ep{episode:05d}-{tag}"


def numbered(stem: str, copy: int) -> str:
    """The file name of copy ``copy`` of ``stem``: ``STEM.jsonl``, ``STEM-2.jsonl``, ..."""
    return f"{stem}{'' if copy == 1 else f'-{copy}'}{SUFFIX}"


def replay_name(seed: int, episode: int, tag: str, copy: int = 1, agent: str = DEFAULT_LEARNER) -> str:
    return numbered(replay_stem(seed, episode, tag, agent), copy)


class ReplayRecorder:
    """Saves a training or test run's replays into ``directory`` (created if needed).

    ``checksum`` is called at each save and gives the table's checksum at that
    moment (``None`` when there is no table to name)."""

    def __init__(
        self,
        directory: Path,
        *,
        scene: SceneConfig,
        learn: LearnConfig,
        seed: int,
        agent: str,
        every: int | None = None,
        checksum: Callable[[], str | None] | None = None,
        name: str | None = None,
    ) -> None:
        if every is not None and (isinstance(every, bool) or not isinstance(every, int) or every < 1):
            raise UarmError(f"must be a positive whole number of episodes, got {every!r}", "--record-every")
        self.directory = ensure_dir(directory)
        self.scene = scene
        self.learn = learn
        self.seed = seed
        self.agent = agent
        self.every = every
        self.checksum = checksum
        self.name = name  # the run's file stem: replays are NAME-ep01366-first-success.jsonl
        self.failed: list[str] = []  # replays that could not be written (on_episode warns and goes on)
        self.saved: list[Path] = []
        self.last_episode = 0  # the latest training episode passed to wants()

    def wants(self, episode: int, first_success_seen: bool, numbered: bool = True) -> "bool | str":
        """Keep step records for training episode ``episode``? Every ``every``-th: True;
        before the first success: only if it succeeds (``RECORD_IF_SUCCESS``: an actor
        then sends none of a failed episode's); else False. ``numbered`` False: the
        episode is applied under a number not known yet (async actors', in arrival
        order), so with ``every`` set any episode may become an every-th one: True."""
        self.last_episode = episode
        if self.every is not None and (episode % self.every == 0 or not numbered):
            return True
        return RECORD_IF_SUCCESS if not first_success_seen else False

    def save(
        self,
        result: EpisodeResult,
        tag: str,
        *,
        episode: int | None = None,
        path: Path | None = None,
        rng: str | None = None,
        stem: str | None = None,
    ) -> Path:
        """Save a recorded episode as a replay and return its path.

        ``episode`` names the training episode a greedy test (``result.episode``
        0) belongs to; by default the last one :meth:`wants` saw. ``path``
        chooses the file instead of a generated name; it must not exist. ``stem``
        chooses the name's stem; the first free ``STEM.jsonl``, ``STEM-2.jsonl``, ... is taken.
        ``rng`` is the episode generator's seed string when it is not the
        trainer's ``episode_seed(seed, result.episode)``."""
        if result.steps is None:
            raise ValueError("this episode kept no step records; run it with record=True")
        if tag not in TAGS:
            raise ValueError(f"unknown replay tag {tag!r}; known tags: {', '.join(TAGS)}")
        if episode is None:
            episode = self.last_episode if result.greedy else result.episode
        header = make_header(
            result,
            scene=self.scene,
            learn=self.learn,
            seed=self.seed,
            agent=self.agent,
            tag=tag,
            episode=episode,
            table_checksum=self.checksum() if self.checksum is not None else None,
            rng=rng if rng is not None else result.rng,
        )
        if path is not None:
            saved = save_replay(path, header, result.steps)
        else:
            saved = self._save_new(header, result, stem or replay_stem(self.seed, episode, tag, self.agent, self.name))
        self.saved.append(saved)
        return saved

    def _save_new(self, header: dict[str, Any], result: EpisodeResult, stem: str) -> Path:
        assert result.steps is not None
        for copy in itertools.count(1):
            if copy > MAX_NAME_ATTEMPTS:
                break
            target = self.directory / numbered(stem, copy)
            try:
                return save_replay(target, header, result.steps)
            except ReplayExistsError:
                continue
        raise UarmError(f"{MAX_NAME_ATTEMPTS} replays of this episode already exist", self.directory)

    def on_episode(self, run: "TrainingRun", result: EpisodeResult) -> None:
        """As an observer of a :class:`~uarm_tui.learn.run.TrainingRun`. A replay
        that cannot be written (a full disk, a refused header) is a warning, not
        the end of the run: the table, the CSV and the log still get saved."""
        try:
            self.after_episode(run, result)
        except (UarmError, OSError) as exc:
            self.failed.append(str(exc))
            print(f"uarm-tui: warning: a replay was not saved: {exc}", file=sys.stderr)

    def after_episode(self, run: Any, result: EpisodeResult) -> list[Path]:
        """The default recording of a training run, to call after each episode.

        Saves the first successful episode, every ``every``-th one, and, right
        after the episode at which the greedy policy first became optimal, a
        greedy test episode (``first-optimal``). ``run`` is a
        :class:`~uarm_tui.learn.run.TrainingRun` (or anything with its ``progress``
        and ``test_episode``); the Q-values recorded are its learner's ``values``."""
        out: list[Path] = []
        p = run.progress
        if result.steps is not None:
            if result.success and p.first_success == result.episode:
                out.append(self.save(result, "first-success"))
            if self.every is not None and result.episode % self.every == 0:
                out.append(self.save(result, "every"))
        if p.first_optimal == result.episode:
            out.append(self.save(run.test_episode(record=True), "first-optimal", episode=result.episode))
        return out
