"""How a :class:`~uarm_tui.sim.model.SceneModel` hands what it simulated to other
processes' models of the same scene, so that no transition is simulated twice:
as plain data through a pipe (:meth:`take_fresh`, :meth:`add_known`: Ray, and the
deterministic actors), or in place through a shared table on one machine
(:meth:`share_through`, ``sim/shared_transitions.py``). The cache is exact, so
sharing never changes an outcome, only how fast it comes."""

from __future__ import annotations

import itertools
import mmap
from typing import Any

from uarm_tui.sim.interface import RULE_BY_NUMBER
from uarm_tui.sim.shared_transitions import PATH_NONE, PATH_STORED, PATH_STRAIGHT, SharedRecord, SharedTransitions, table_bytes
from uarm_tui.sim.state import ArmState
from uarm_tui.sim.transition import Transition


class TransitionSharing:
    """The sharing half of :class:`~uarm_tui.sim.model.SceneModel` (a mixin: it reads
    the model's cache, codec, lattice and world)."""

    _shared: SharedTransitions | None = None
    _store: SharedTransitions | None = None  # this model's own compact records, once the dictionary filled
    _store_map: Any = None
    evicted = 0  # transitions dropped from the dictionary (still in the compact store)
    cache_limit: int
    # the model's, read here
    codec: Any
    interned: Any
    rest_pose: Any
    lattice: Any
    world: Any
    n_actions: int
    cache_enabled: bool
    _cache: dict
    _known: dict
    _fresh: list | None

    # --- handed over as data (through the parent, or over Ray) -----------------------
    def note_fresh(self) -> None:
        """From now on, keep every transition simulated here for :meth:`take_fresh`:
        parallel actors hand theirs to the others, so no transition is simulated
        twice in two processes (the cache is exact, so sharing never changes a result)."""
        if self._fresh is None:
            self._fresh = []

    def take_fresh(self) -> list[tuple]:
        """The transitions simulated here since the last call, oldest first, each
        as plain data ``(state, action, next state, rule number, path, object, bin)``
        (the rest is rebuilt from those: a tenth of the pickle)."""
        out = self._fresh or []
        if self._fresh is not None:
            self._fresh = []
        return [(key[0], key[1], t.state, t.rule.number, t.path, t.object, t.bin) for key, t in out]

    def add_known(self, entries: "list[tuple]") -> int:
        """Take transitions another process simulated (``take_fresh``'s entries),
        to be rebuilt when first needed; returns how many were new here."""
        if not self.cache_enabled:
            return 0
        cache, known, added = self._cache, self._known, 0
        for entry in entries:
            key = (entry[0], entry[1])
            if key not in cache and key not in known:
                known[key] = entry
                added += 1
        return added

    def _take_known(self, key: tuple[ArmState, int]) -> Transition | None:
        """The transition of ``key`` if another process simulated it, now cached here."""
        entry = self._known.pop(key, None)
        if entry is None:
            return None
        _, _, nxt, rule_number, path, obj, bin_pose = entry
        return self._rebuilt(key, nxt, rule_number, path, obj, bin_pose, self.codec.encode(nxt))

    def _rebuilt(self, key: tuple[ArmState, int], nxt: ArmState, rule_number: int, path: Any, obj: Any,
                 bin_pose: Any, code: int) -> Transition:
        """A transition rebuilt from its plain data (another process's entry, or a record), now cached here."""
        rule = RULE_BY_NUMBER[rule_number]
        nxt, described, code, _ = self.interned(nxt, code)
        t = Transition(nxt, rule.reward, rule, path, obj, self.rest_pose(bin_pose, nxt.bin), code, described)
        if self.cache_enabled:
            self._remember(key, t)
        return t

    # --- in place, through a shared table (actor-learners on one machine) -------------
    def shared_table_bytes(self, writers: int) -> int:
        """The size of a shared transition table of this scene for ``writers`` processes."""
        return table_bytes(self.codec.n * self.n_actions, writers)

    def share_through(self, buffer: memoryview, writer: int, writers: int) -> SharedTransitions:
        """From now on, read transitions other processes simulated from ``buffer`` (a
        shared mapping of :meth:`shared_table_bytes`), and write there, as writer
        ``writer``, those simulated here."""
        self._shared = SharedTransitions(buffer, self.codec.n * self.n_actions, writer, writers)
        return self._shared

    def unshare(self) -> None:
        """Stop using the shared table (what was read from it stays cached here)."""
        if self._shared is not None:
            self._shared.release()
            self._shared = None

    # --- remembering: a bounded dictionary over a compact store -------------------------
    @property
    def _records(self) -> SharedTransitions | None:
        """Where transitions are kept as compact records: the shared table, else this
        model's own store (made when the dictionary first fills), else nowhere yet."""
        return self._shared if self._shared is not None else self._store

    def _remember(self, key: tuple[ArmState, int], t: Transition) -> None:
        """Cache ``t``; past ``cache_limit`` transitions, the oldest half leave the
        dictionary (each is still in the compact store, a few microseconds to rebuild)."""
        cache = self._cache
        cache[key] = t
        if len(cache) <= self.cache_limit:
            return
        if self._records is None:
            n_pairs = self.codec.n * self.n_actions
            self._store_map = mmap.mmap(-1, table_bytes(n_pairs, 1))  # anonymous: pages filled on first touch
            self._store = SharedTransitions(memoryview(self._store_map), n_pairs, 0, 1)
            for (s, a), kept in cache.items():
                self._give_record(s, a, kept)
        drop = list(itertools.islice(cache, len(cache) // 2))
        for old in drop:
            cache.pop(old, None)
        self.evicted += len(drop)

    def _take_record(self, s: ArmState, action: int) -> Transition | None:
        """The transition of ``(s, action)`` if this or another process simulated it, now cached here."""
        store = self._records
        assert store is not None
        rec = store.get(self.codec.encode(s) * self.n_actions + action)
        if rec is None:
            return None
        path = rec.path
        if rec.path_kind == PATH_STRAIGHT:
            lat = self.lattice
            path = self.world.free_path(lat.cell_point(s.gripper), lat.cell_point(lat.move_target(s.gripper, action)))
        return self._rebuilt((s, action), self.codec.decode(rec.next_code), rec.rule, path, rec.object, rec.bin, rec.next_code)

    def _give_record(self, s: ArmState, action: int, t: Transition) -> None:
        """Write a transition simulated here to the shared table (or this model's store)."""
        store = self._records
        assert store is not None
        kind = PATH_NONE
        if t.path:
            lat = self.lattice
            straight = lat.is_move(action) and t.path == self.world.free_path(
                lat.cell_point(s.gripper), lat.cell_point(lat.move_target(s.gripper, action)))
            kind = PATH_STRAIGHT if straight else PATH_STORED
        store.put(self.codec.encode(s) * self.n_actions + action, SharedRecord(t.obs, t.rule.number, kind, t.path, t.object, t.bin))
