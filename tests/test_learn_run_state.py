"""One home for a run's state (RunState, TrainingRun) and one stop decision
(TrainingRun.after_episode), checked on the source itself and on behaviour."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import Progress, RunState
from uarm_tui.learn.stopping import BUDGET, INTERRUPTED, MAX_EPISODES, STOP_RULE
from uarm_tui.sim.env import PickPlaceEnv

PACKAGE = Path(__file__).parents[1] / "uarm_tui"


def _modules(*under: str) -> list[Path]:
    return sorted(p for d in under for p in (PACKAGE / d).rglob("*.py"))


def _functions(tree: ast.AST) -> dict[ast.AST, str]:
    """Each node's enclosing ``Class.function`` (or ``function``) name."""
    where: dict[ast.AST, str] = {}

    def visit(node: ast.AST, name: str) -> None:
        for child in ast.iter_child_nodes(node):
            inner = name
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                inner = f"{name}.{child.name}" if name else child.name
            where[child] = inner
            visit(child, inner)

    visit(tree, "")
    return where


def _where(paths: list[Path], match) -> list[str]:
    found = []
    for path in paths:
        tree = ast.parse(path.read_text())
        where = _functions(tree)
        for node in ast.walk(tree):
            if match(node):
                found.append(f"{path.relative_to(PACKAGE)}:{where.get(node, '')}")
    return found


def test_stop_reason_is_set_in_one_place() -> None:
    def sets_stop_reason(node: ast.AST) -> bool:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, (ast.AnnAssign, ast.AugAssign)) else []
        return any(isinstance(t, ast.Attribute) and t.attr == "stop_reason" for t in targets)

    assert _where(_modules("."), sets_stop_reason) == [
        "learn/run.py:TrainingRun.__init__",  # a resumed table's, until an episode decides anew
        "learn/run.py:TrainingRun._decided",  # only after_episode calls it
    ]


def test_max_episodes_is_compared_in_one_place() -> None:
    def compares_max_episodes(node: ast.AST) -> bool:
        return isinstance(node, ast.Compare) and any(
            isinstance(n, ast.Attribute) and n.attr == "max_episodes" for n in ast.walk(node)
        )

    assert _where(_modules("learn", "ui"), compares_max_episodes) == ["learn/run.py:TrainingRun.after_episode"]


def test_nothing_outside_the_run_reaches_into_its_optima() -> None:
    private = lambda n: isinstance(n, ast.Attribute) and n.attr in ("_optima", "_optimum")  # noqa: E731
    assert [w for w in _where(_modules("."), private) if not w.startswith("learn/run.py:")] == []


def test_one_run_object_with_one_name_for_the_learners_name_and_one_for_the_learner() -> None:
    """A run is one object (no trainer behind it to forward to): ``learner_name`` is
    the name, ``learner`` the object; ``agent`` names neither, on the run or its state."""
    run = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 0, "sarsa"))
    assert run.learner_name == "sarsa" and isinstance(run.learner_name, str)
    assert run.learner.name == "sarsa" and run.values is run.learner.values
    assert not hasattr(run, "trainer") and not hasattr(run, "agent")
    assert not hasattr(RunState(LearnConfig(), 0), "agent")
    assert not (PACKAGE / "learn" / "trainer.py").exists()
    uses = lambda n: isinstance(n, ast.Attribute) and n.attr == "trainer" and isinstance(n.value, ast.Name) and n.value.id in ("run", "run_")  # noqa: E731
    assert _where(_modules("."), uses) == []


def test_one_state_type_for_the_run_and_the_session() -> None:
    import inspect

    from uarm_tui.ui.models.session import TrainingSession

    for cls in (TrainingRun, TrainingSession):
        params = inspect.signature(cls.__init__).parameters
        assert "state" in params and not {"table", "progress", "seed", "agent", "history", "stop_reason"} & set(params), cls


def _trainer(**learn) -> TrainingRun:
    return TrainingRun(PickPlaceEnv(), RunState(LearnConfig(**learn), 0))


def test_the_one_decision_covers_every_stop_in_its_order() -> None:
    t = _trainer(max_episodes=3, min_episodes=0)
    assert [r.episode for r in t.episodes()] == [1, 2, 3] and t.stop_reason == MAX_EPISODES
    assert list(t.episodes()) == [] and t.stop_reason == MAX_EPISODES  # at the limit: not one more episode
    t = _trainer()
    assert len(list(t.episodes(budget=2))) == 2 and t.stop_reason == BUDGET
    assert len(list(t.episodes(interrupted=lambda: True))) == 1 and t.stop_reason == INTERRUPTED
    r = t.train_episode()
    assert t.after_episode(r, budget_used=True, interrupted=True) == INTERRUPTED  # Ctrl-C before a budget
    assert t.after_episode(r) is None and t.stop_reason is None


def test_a_resumed_stop_stays_until_an_episode_decides() -> None:
    state = RunState(LearnConfig(max_episodes=5), 0, progress=Progress(episodes=2), stop_reason=STOP_RULE)
    run = TrainingRun(PickPlaceEnv(), state)
    assert run.at_limit() is None and run.stop_reason == STOP_RULE
    run.run_one()
    assert run.stop_reason is None  # the episode was decided: go on
    assert state.progress == Progress(episodes=2)  # the state is copied, never changed


def test_a_dashboard_past_the_rule_still_stops_at_max_episodes() -> None:
    """``rule=False`` (the dashboard trains on past the stopping rule) leaves max_episodes in force."""
    t = _trainer(max_episodes=1, min_episodes=0)
    r = t.train_episode()
    t.stopping_rule = lambda r: True  # type: ignore[method-assign]
    assert t.after_episode(r, rule=False) == MAX_EPISODES and t.stopped_by_rule
    assert t.after_episode(r) == STOP_RULE


@pytest.mark.parametrize("agent", ["qlearning", "sarsa"])
def test_training_run_gives_what_callers_outside_learn_need(agent) -> None:
    run = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 0, agent))
    assert run.solved_optima is None
    optimum = run.solve()
    assert run.solved_optima is not None and run.optimum == optimum
    other = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 1, agent))
    other.share_optima(run.solved_optima)
    assert other.solved_optima is run.solved_optima  # nothing solved twice
    assert run.next_epsilon() == LearnConfig().epsilon_for(1)
    planner = TrainingRun(PickPlaceEnv(), RunState(LearnConfig(), 0, "dyna-q"))
    assert planner.next_epsilon() == 0.0  # under its optimism epsilon is ignored (the CSV logs 0 too)
    assert run.learner.name == agent and run.values is run.learner.values
    assert len(run.test_layouts()) == run.layouts == 1
