"""Every learner, with its default settings, learns the default scene's optimum.

Seeds 0 to 4, to the stopping rule (or ``max_episodes``; see FAST below); then
the greedy test episode must be the exact optimum (fewest actions, best return, from the
solver). Documented exceptions (docs/learners.md):

* ``random`` never uses its table, never succeeds, so its run ends at
  ``max_episodes`` and nothing is claimed about its greedy policy.

A stop by the rule now also requires the greedy test policy to be optimal after
the stopping episode's own updates; before, ``double-q``'s stopping episode could
flip a near-tie on the path (seed 4 stopped at episode 4,102 with a greedy
policy that was not optimal; now it stops at 4,147 with one that is).
"""

from __future__ import annotations

import pytest

from uarm_tui.learn.agents import tabular_learners
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.run import TrainingRun
from uarm_tui.learn.run_state import RunState

SEEDS = range(5)
# The defaults, but the rule may fire from the first episode: for the new learners an
# episode without exploration is the test episode, so the rule alone proves the policy.
# Q-learning keeps the report's min_episodes: its rule counts random tie-breaks as
# greedy, and it needs those 2,500 episodes to be safe from a lucky one.
FAST = LearnConfig(min_episodes=0)


@pytest.fixture(scope="module")
def env():
    from uarm_tui.sim.env import PickPlaceEnv

    return PickPlaceEnv()


@pytest.fixture(scope="module")
def optimum(env):
    from uarm_tui.learn.solver import solve

    return solve(env)


@pytest.mark.parametrize("agent", [a for a in tabular_learners() if a != "random"])
def test_learner_converges_to_the_optimum(env, optimum, agent: str) -> None:
    for seed in SEEDS:
        trainer = TrainingRun(env, RunState(LearnConfig() if agent == "qlearning" else FAST, seed, agent), optimum=optimum)
        reached = False
        for _ in trainer.episodes():
            reached = reached or trainer.progress.first_optimal is not None
        g = trainer.test_episode()
        assert reached or trainer.greedy_is_optimal(), (agent, seed)
        assert trainer.stopped_by_rule, (agent, seed)
        assert (g.success, g.actions, g.reward) == (True, optimum.least_actions, optimum.best_return), (agent, seed)


def test_random_agent_never_gets_there(env, optimum) -> None:
    trainer = TrainingRun(env, RunState(LearnConfig(max_episodes=2_000), 0, "random"), optimum=optimum)
    successes = sum(r.success for r in trainer.episodes())
    assert successes == 0 and trainer.stop_reason == "max_episodes"
