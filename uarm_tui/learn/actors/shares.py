"""What actor-learners share, by kind of values: a Q-table's rows, or a network's online weights.

How each kind is put in shared memory, built on in a child, reported and taken back (docs/training.md)."""

from __future__ import annotations

from typing import Any

from uarm_tui.learn.shared_table import CONTROL_BYTES, SharedQTable, SharedSegment


class TableShare:
    """A Q-table in shared memory: rows live there, the parent hears of every created row."""

    wants_transitions = False  # a child's report needs no transitions

    def __init__(self, agent: Any) -> None:
        self.shared = SharedQTable.create(agent.values)
        agent.table = self.shared  # this process's learner now reads and writes the shared rows
        self.segment = self.shared.segment

    def child_args(self) -> tuple:
        return ("table", self.shared.n_states, self.shared.n_actions, self.shared.q_init)

    @staticmethod
    def child_values(args: tuple, segment: SharedSegment, env: Any, spec: Any) -> Any:
        _, n_states, n_actions, q_init = args
        return SharedQTable(n_states, n_actions, q_init, segment)

    def take(self, agent: Any, report: list) -> None:
        self.shared.note_visited(report)

    def note_own(self, agent: Any, transitions: list) -> None:
        """The parent's own episode (its rows are known to it already)."""

    def release(self, agent: Any) -> None:
        agent.table = self.shared.copy()
        self.shared.release()


class NetworkShare:
    """A network's online weights in shared memory; the states learnt from, counted once
    over every actor-learner (each reports the states new to it, by their bytes)."""

    wants_transitions = True

    def __init__(self, agent: Any, shared_adam: bool = False) -> None:
        values = agent.values
        params = list(values.online.parameters())
        size = segment_bytes(params, shared_adam)
        self.segment = SharedSegment(size + CONTROL_BYTES)
        bind(values, self.segment, copy_in=True, adam=shared_adam)
        self.layers = tuple(values.layers)
        self.shared_adam = shared_adam
        self.states: set[bytes] = set()

    def child_args(self) -> tuple:
        return ("network", self.layers, self.shared_adam)

    @staticmethod
    def child_values(args: tuple, segment: SharedSegment, env: Any, spec: Any) -> Any:
        from uarm_tui.learn.agents import learner_entry

        values = learner_entry(spec.agent).cls.initial_values(env, spec.learn, None)
        if tuple(values.layers) != tuple(args[1]):
            raise RuntimeError(f"layers {values.layers} where the parent shares {args[1]}")
        bind(values, segment, copy_in=False, adam=bool(args[2]))
        values.target.load_state_dict(values.online.state_dict())
        return values

    def take(self, agent: Any, report: list) -> None:
        self.states.update(report)
        agent.values.learnt_from = len(self.states)

    def note_own(self, agent: Any, transitions: list) -> None:
        from uarm_tui.learn.novelty import state_key

        self.states.update(state_key(t[0]) for t in transitions)
        agent.values.learnt_from = len(self.states)

    def release(self, agent: Any) -> None:
        unbind(agent.values)
        self.segment.close()


class TableChild:
    """A child's side of a shared table: what it sends with each episode is the rows it created."""

    wants_transitions = TableShare.wants_transitions

    def values(self, args: tuple, segment: SharedSegment, env: Any, spec: Any) -> Any:
        return TableShare.child_values(args, segment, env, spec)

    def report(self, agent: Any, transitions: list) -> list:
        return agent.values.take_created()


class NetworkChild:
    """A child's side of shared weights: it reports the states it learnt from that are new to it."""

    wants_transitions = NetworkShare.wants_transitions

    def __init__(self) -> None:
        self.seen: set[bytes] = set()  # states this child has reported

    def values(self, args: tuple, segment: SharedSegment, env: Any, spec: Any) -> Any:
        return NetworkShare.child_values(args, segment, env, spec)

    def report(self, agent: Any, transitions: list) -> list:
        from uarm_tui.learn.novelty import state_key

        new = []
        for t in transitions:
            key = state_key(t[0])
            if key not in self.seen:
                self.seen.add(key)
                new.append(key)
        return new


def share_of(agent: Any, shared_adam: bool = False) -> TableShare | NetworkShare:
    """How the registry says ``agent``'s actor-learners share its values. ``shared_adam``: a
    network's Adam moments and step counts shared too (one optimiser state for all, as
    A3C's shared RMSProp), not one Adam per actor-learner."""
    from uarm_tui.learn.agents import learner_entry

    how = learner_entry(agent.name).hogwild
    if how is None:
        raise ValueError(f"{agent.name}'s actor-learners cannot share its values")
    return TableShare(agent) if how == "table" else NetworkShare(agent, shared_adam)


def child_share(kind: str) -> TableChild | NetworkChild:
    """A child's side of ``kind`` (the parent's ``child_args()[0]``)."""
    return TableChild() if kind == "table" else NetworkChild()


def segment_bytes(params: list, adam: bool) -> int:
    """The weights (float32), and with ``adam`` both moments and one step count per parameter."""
    weights = sum(p.numel() for p in params) * 4
    return weights * 3 + len(params) * 4 if adam else weights


def bind(values: Any, segment: SharedSegment, copy_in: bool, adam: bool = False) -> None:
    """Make every online weight (``adam``: and Adam's moments and step) a view of
    ``segment``; ``copy_in``: with the values this process has now."""
    torch = values.torch
    offset = 0

    def view_of(count: int, shape: Any, source: Any) -> Any:
        nonlocal offset
        view = torch.frombuffer(segment.map, dtype=torch.float32, count=count, offset=offset).view(shape)
        if copy_in and source is not None:
            view.copy_(source)
        offset += count * 4
        return view

    params = list(values.online.parameters())
    for p in params:
        p.data = view_of(p.numel(), p.shape, p.data)
    if not adam:
        return
    state = values.optimizer.state
    for p in params:
        old = state.get(p) or {}
        exp_avg = view_of(p.numel(), p.shape, old.get("exp_avg"))
        exp_avg_sq = view_of(p.numel(), p.shape, old.get("exp_avg_sq"))
        step = view_of(1, (), old.get("step"))
        state[p] = {"step": step, "exp_avg": exp_avg, "exp_avg_sq": exp_avg_sq}


def unbind(values: Any) -> None:
    """Give every online weight (and Adam's state) its own memory again (the segment can go)."""
    for p in values.online.parameters():
        p.data = p.data.clone()
        st = values.optimizer.state.get(p)
        if st:
            values.optimizer.state[p] = {k: v.clone() if hasattr(v, "clone") else v for k, v in st.items()}
