"""The shared transition table (sim/shared_transitions.py): what one process's model
simulated, another's reads in place, and what it reads is exactly what it would have
simulated (checked against a third model that shares nothing)."""

from __future__ import annotations

import json
import mmap
from collections import deque

import pytest

from uarm_tui.sim.config import LayoutSpec, SceneConfig
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.factory import make_env
from uarm_tui.sim.shared_transitions import (
    PATH_NONE, PATH_STORED, PATH_STRAIGHT, SharedRecord, SharedTransitions, table_bytes,
)

RANDOM = SceneConfig(actions="relative", layout=LayoutSpec(object="random", bin="random"))


def some_pairs(env, limit: int) -> list[tuple[int, int]]:
    """(state code, action) pairs breadth first from every layout's start, every action of each state."""
    starts = [env.layout_start_obs(k) for k in range(len(env.layouts))]
    seen, queue, pairs = set(starts), deque(starts), []
    while queue and len(pairs) < limit:
        code = queue.popleft()
        if env.decode(code).terminal:
            continue
        for a in range(env.action_space.n):
            pairs.append((code, a))
            nxt = env.transition(code, a).obs
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return pairs


def same(t, u) -> bool:
    """Equal transitions, and equal down to the bytes a replay or CSV would write."""
    return t == u and t.path == u.path and t.obs == u.obs and json.dumps(t.info) == json.dumps(u.info)


@pytest.fixture(scope="module")
def pairs():
    return some_pairs(make_env(RANDOM), 6_000)


def test_what_one_model_simulated_another_reads_exactly_without_physics(pairs):
    writer, reader, plain = make_env(RANDOM), make_env(RANDOM), PickPlaceEnv(RANDOM, cache=False)
    buffer = memoryview(mmap.mmap(-1, writer.shared_table_bytes(2)))
    written = writer.share_through(buffer, 0, 2)
    read = reader.share_through(buffer, 1, 2)
    for code, a in pairs:
        writer.transition(code, a)
    for code, a in pairs:
        assert same(reader.transition(code, a), plain.transition(code, a)), (reader.decode(code), a)
    assert reader.simulated_count == 0 and read.taken == written.stored == len(pairs)
    n = reader.action_space.n
    kinds = {written.get(code * n + a).path_kind for code, a in pairs}
    assert kinds == {PATH_NONE, PATH_STRAIGHT, PATH_STORED}  # contact paths are stored, straight ones rebuilt


def test_a_torn_record_is_simulated_again_not_read(pairs):
    writer, reader = make_env(RANDOM), make_env(RANDOM)
    raw = mmap.mmap(-1, writer.shared_table_bytes(2))
    buffer = memoryview(raw)
    writer.share_through(buffer, 0, 2)
    reader.share_through(buffer, 1, 2)
    code, a = pairs[0]
    truth = writer.transition(code, a)
    arena = 8 * reader.model.codec.n * reader.action_space.n
    raw[arena + 8 + 40] ^= 0xFF  # one byte of the first record's body changes (a write not yet all there)
    assert same(reader.transition(code, a), truth) and reader.simulated_count == 1


def test_a_full_arena_stops_writing_and_keeps_what_it_wrote():
    n_pairs, small = 4, 200
    buffer = memoryview(bytearray(table_bytes(n_pairs, 1, small)))
    table = SharedTransitions(buffer, n_pairs, 0, 1, arena_bytes=small)
    record = SharedRecord(7, 1, 0, (), (0.1, 0.2, 0.0), (0.3, 0.4, 0.0))
    for pair in range(n_pairs):
        table.put(pair, record)
    assert table.full and 0 < table.stored < n_pairs
    assert all(table.get(p) == record for p in range(table.stored))
    assert all(table.get(p) is None for p in range(table.stored, n_pairs))


def test_a_restarted_writer_appends_after_its_last_record():
    buffer = memoryview(bytearray(table_bytes(3, 1, 4096)))
    first = SharedTransitions(buffer, 3, 0, 1, 4096)
    a, b = SharedRecord(1, 1, 0, (), None, (0.0, 0.0, 0.0)), SharedRecord(2, 2, 2, ((0.1, 0.2, 0.3),) * 3, None, (1.0, 1.0, 0.5))
    first.put(0, a)
    again = SharedTransitions(buffer, 3, 0, 1, 4096)  # a killed actor-learner started again
    again.put(1, b)
    assert again.get(0) == a and again.get(1) == b and again.get(2) is None


def test_a_buffer_too_small_or_a_bad_writer_is_refused():
    with pytest.raises(ValueError, match="too small"):
        SharedTransitions(memoryview(bytearray(100)), 10, 0, 1)
    with pytest.raises(ValueError, match="outside"):
        SharedTransitions(memoryview(bytearray(table_bytes(1, 2, 64))), 1, 2, 2, 64)


def test_a_record_of_another_pair_is_not_read_as_this_one():
    buffer = memoryview(bytearray(table_bytes(4, 1, 4096)))
    table = SharedTransitions(buffer, 4, 0, 1, 4096)
    table.put(1, SharedRecord(7, 1, 0, (), None, (0.0, 0.0, 0.0)))
    index = buffer[: 8 * 4].cast("q")
    index[2] = index[1]  # slot 2 pointing at pair 1's record (a bug, or a stray write)
    assert table.get(1) is not None and table.get(2) is None


def test_past_its_limit_a_model_keeps_the_rest_as_records_and_gives_the_same_transitions(pairs):
    """A small dictionary: every transition met again is the one a model that keeps
    everything simulates, rebuilt from its record, with no physics."""
    small = PickPlaceEnv(RANDOM)
    small.model.cache_limit = 500
    plain = PickPlaceEnv(RANDOM, cache=False)
    for code, a in pairs:
        small.transition(code, a)
    simulated = small.simulated_count
    assert small.model.evicted > 0 and small.model.cache_size <= 501
    for code, a in pairs:
        assert same(small.transition(code, a), plain.transition(code, a)), (small.decode(code), a)
    assert small.simulated_count == simulated  # all from the records
