"""What a Ray actor-learner keeps of the values, and what it pushes and pulls, by kind:
a Q-table's rows (:class:`TableCopy`) or a network's online weights (:class:`NetworkCopy`).

A network's actor-learner keeps its own Adam, target network, replay buffer, tried
pairs and guide, as on one machine (``learn/actors/shares.py``); only the online
weights travel. Each push is the weights with the weights as last pulled, so the
server adds the difference (:class:`~uarm_tui.learn.actors.parameter_server.NetworkServer`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from uarm_tui.learn.actors.parameter_server import Rows, TrackedQTable, Weights, rows_of


class TableCopy:
    """A Q-table's copy (``base``: each row as last pulled or pushed)."""

    def __init__(self, shape: tuple[int, int, float], full: dict[int, list[float]]) -> None:
        self.values = TrackedQTable(*shape)
        self.values.rows = {s: list(r) for s, r in full.items()}
        self.base = {s: list(r) for s, r in full.items()}

    def take(self, pull: Rows) -> None:
        rows = self.values.rows
        for s, v in zip(pull.states.tolist(), pull.values.tolist()):
            rows[s] = v
            self.base[s] = list(v)

    def push(self) -> Rows:
        t = self.values
        blank = [t.q_init] * t.n_actions
        new: dict[int, list[float]] = {}
        base: dict[int, list[float]] = {}
        for s in t.touched:
            row, was = t.rows[s], self.base.get(s)
            if was is None or row != was:  # a new row is news even at q_init: the saved table lists it
                new[s], base[s] = row, blank if was is None else was
                self.base[s] = list(row)
        t.touched = set()
        return rows_of(new, t.n_actions, base)

    def learnt_from(self, transitions: list) -> list:
        return []  # the table's rows say what was learnt from


class NetworkCopy:
    """A network learner's own values, with the online weights as last pulled or pushed."""

    def __init__(self, spec: Any, env: Any, full: np.ndarray) -> None:
        from uarm_tui.learn.actors.shares import NetworkChild

        self.values = spec.learner.cls.initial_values(env, spec.learn, None)
        self.values.receive(full)
        self.values.target.load_state_dict(self.values.online.state_dict())
        self.base = np.array(full, dtype="<f4")
        self._child = NetworkChild()

    def take(self, pull: Weights) -> None:
        if len(pull.values):
            self.values.receive(pull.values)
            self.base = np.array(pull.values, dtype="<f4")

    def push(self) -> Weights:
        new = self.values.published()
        push = Weights(new, self.base)
        self.base = new
        return push

    def learnt_from(self, transitions: list) -> list:
        """The states it learnt from that it had not reported (the server counts them once)."""
        return self._child.report(None, transitions)


def copy_of(spec: Any, env: Any, shape: Any, full: Any) -> TableCopy | NetworkCopy:
    """The copy the registry's ``hogwild`` kind of ``spec``'s learner calls for."""
    return NetworkCopy(spec, env, full) if spec.learner.hogwild == "network" else TableCopy(shape, full)
