"""Settings of the function-approximation learners (``linear-q``, ``dqn``): ``[learn.network]``.

Exploration keeps ``[learn]``'s epsilon schedule and the discount is ``[learn]``'s
``discount``, so a table and a network on the same scene are compared under the
same task; everything below is what only a network has.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from uarm_tui.settings import Choice, Range, setting, to_mapping, validate_ranges

MAX_PARAMETERS = 2_000_000  # a network larger than this is refused before it is built
STATE, EGOCENTRIC, LOCAL = "state", "egocentric", "local"
LOCAL_REACH = 2  # steps along an axis within which novelty = "local" sees the object's offset
NATIVE, PORTABLE = "native", "portable"  # [learn.network] kernels
OPENING_DEFAULTS = {"opening_epsilon": 0.0, "opening_steps": 0}  # to_dict leaves them out at these
PORTABLE_ENVIRONMENT = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"}  # what counts as the same state for the untried-pairs optimism


@dataclasses.dataclass(frozen=True)
class NetworkConfig:
    """DQN's multilayer perceptron, replay buffer and target network (defaults in
    docs/learners.md), and linear-q's step size."""

    hidden_units: int = setting(256, "units in each hidden layer of the MLP", Range(1, 1024))
    hidden_layers: int = setting(2, "hidden layers of the MLP", Range(1, 4))
    learn_rate: float = setting(6.3e-4, "Adam's step size (dqn)", Range(0.0, 1.0, lo_open=True))
    batch_size: int = setting(128, "transitions per gradient step (dqn)", Range(1, 4096))
    replay_size: int = setting(20_000, "transitions the replay buffer keeps, oldest dropped first (dqn)", Range(1, 1_000_000))
    learning_starts: int = setting(500, "transitions collected before the first gradient step (dqn)", Range(0, 1_000_000))
    train_every: int = setting(1, "environment steps per gradient step (dqn)", Range(1, 1000))
    target_update: int = setting(250, "gradient steps between copies of the online network to the target (dqn)", Range(1, 10_000_000))
    prioritized: bool = setting(True, "prioritized replay: draw transitions in proportion to |TD error|^priority_alpha (dqn)")
    priority_alpha: float = setting(0.6, "how strongly priorities skew the draw (0: uniform) (dqn)", Range(0.0, 1.0))
    priority_beta: float = setting(0.4, "importance-sampling correction of prioritized draws (1: full) (dqn)", Range(0.0, 1.0))
    n_step: int = setting(
        1, "rewards each replayed transition sums before its target bootstraps: n-step returns, as Rainbow's, "
        "without importance correction (1: one-step targets) (dqn)", Range(1, 10),
    )
    double: bool = setting(True, "Double-DQN target: the online network picks the next action, the target values it")
    max_grad_norm: float = setting(10.0, "gradients are clipped to this norm (dqn)", Range(0.0, 1e6, lo_open=True))
    untried_first: bool = setting(
        True, "optimism for untried pairs: exploration and targets value a pair never tried in its state at q_init, "
        "as an unvisited table row does (the test policy reads the learned values alone)"
    )
    novelty: str = setting(
        STATE, "what the untried-pairs optimism counts as one state: 'state', the exact state; 'egocentric', what the "
        "gripper sees (the simulator's egocentric view: the object's offset, the bin's within [scene] bin_sight steps until "
        "the grasp, height, faces, grip, place), "
        "so a pair tried in one layout is tried in every layout that looks the same from the gripper; 'local', the "
        f"egocentric view with the object's offset seen within {LOCAL_REACH} steps along each axis (further, only its direction): "
        "what one move can touch, so a pair is tried once per neighbourhood, not once per distance",
        Choice((STATE, EGOCENTRIC, LOCAL)),
    )
    skip_blocked: bool = setting(
        False, "leave out the moves the gripper's position blocks (off the lattice or onto the floor: they cost a "
        "move and change nothing, so none is ever optimal): exploration, the greedy policy and the targets' max "
        "choose among the others (the network still computes a value for every action)",
    )
    guide: float = setting(
        0.0, "share of training episodes whose behaviour is a guide table's: a Q-table over the novelty keys "
        "(q_init for new rows, [learn] learn_rate and discount) learnt from every transition; the other episodes "
        "act on the network, whose errors only its own actions expose (0: no guide)",
        Range(0.0, 1.0),
    )
    opening_epsilon: float = setting(
        0.0, "dqn's opening: an episode begun at environment step t < opening_steps explores at least "
        "opening_epsilon + (e - opening_epsilon) * t / opening_steps, e its [learn] epsilon, so the first episodes "
        "are (nearly) random and fill the buffer widely, as SB3's exploration_initial_eps falls over its "
        "exploration_fraction (0: no opening)", Range(0.0, 1.0),
    )
    opening_steps: int = setting(0, "environment steps the opening lasts (dqn; 0: no opening)", Range(0, 100_000_000))
    kernels: str = setting(
        NATIVE, "the CPU kernels dqn computes with: 'native', the fastest this CPU has (a seed's exact bytes then "
        "repeat on the same kind of CPU only); 'portable', ATen's default kernels and MKL's conditional numerical "
        "reproducibility (ATEN_CPU_CAPABILITY=default, MKL_CBWR=COMPATIBLE), chosen before torch loads",
        Choice((NATIVE, PORTABLE)),
    )
    linear_rate: float = setting(0.1, "linear-q's normalised step size (divided by |features|^2 + 1)", Range(0.0, 1.0, lo_open=True))

    def __post_init__(self) -> None:
        validate_ranges(self)

    def layer_sizes(self, n_features: int, n_actions: int) -> tuple[int, ...]:
        return (n_features, *([self.hidden_units] * self.hidden_layers), n_actions)

    def to_dict(self) -> dict[str, Any]:
        """Plain data; the opening only when used (so the keys and manifests made before it stay what they were)."""
        out = to_mapping(self)
        for name, default in OPENING_DEFAULTS.items():
            if out[name] == default:
                del out[name]
        return out

    def opened(self, epsilon: float, step: int) -> float:
        """The exploration rate of an episode begun at environment step ``step`` whose
        schedule gives ``epsilon``: the opening's line while it lasts, never below the schedule."""
        if step >= self.opening_steps:
            return epsilon
        return max(epsilon, self.opening_epsilon + (epsilon - self.opening_epsilon) * step / self.opening_steps)
