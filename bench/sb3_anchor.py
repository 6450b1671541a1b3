"""Stable-Baselines3's DQN on our environment: the anchor that bench_deep.py measures beside ours.

SB3 is installed in the benchmark's environment only (``pip install
stable-baselines3``), never a dependency of the package. It trains on the same
``PickPlaceEnv`` with the same feature observation, the same discount, network
sizes, buffer, batch, target period and learning rate as ``[learn.network]``'s
defaults, and the same episode budget; after every episode a callback asks
whether SB3's greedy policy (``predict(deterministic=True)``) is optimal on every
training layout, walking the exact model as our trainer does, so "episodes to
the first optimal greedy policy" means the same thing for both.
"""

from __future__ import annotations

import time
from typing import Any


def sb3_first_optimal(env: Any, optima: Any, training_layouts: Any, seed: int, budget: int, network: Any,
                      discount: float, epsilon: float, check_every: int = 1) -> dict[str, Any]:
    """Train SB3's DQN until its greedy policy is optimal on every training layout or
    ``budget`` episodes have run; returns episodes, wall time and whether it got there."""
    import torch
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    several = len(env.layouts) > 1

    def greedy_optimal(model: Any) -> bool:
        for k in training_layouts:
            opt = optima[k]
            code = env.start_obs if not several else env.layout_start_obs(k)
            total = 0.0
            for n in range(1, opt.least_actions + 1):
                action, _ = model.predict(env.observe(code), deterministic=True)
                t = env.transition(code, int(action))
                total += t.reward
                if t.terminated:
                    break
                code = t.obs
            if not (t.terminated and t.success and n == opt.least_actions and total >= opt.best_return):
                return False
        return True

    class FirstOptimal(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.episodes = 0
            self.first: int | None = None

        def _on_step(self) -> bool:
            for done in self.locals["dones"]:
                if done:
                    self.episodes += 1
                    if self.episodes % check_every == 0 and greedy_optimal(self.model):
                        self.first = self.episodes
                        return False
            return self.episodes < budget

    model = DQN(
        "MlpPolicy", env, seed=seed, device="cpu", gamma=discount, learning_rate=network.learn_rate,
        buffer_size=network.replay_size, learning_starts=network.learning_starts, batch_size=network.batch_size,
        train_freq=network.train_every, target_update_interval=network.target_update,
        exploration_initial_eps=epsilon, exploration_final_eps=0.0, exploration_fraction=1.0,
        policy_kwargs={"net_arch": [network.hidden_units] * network.hidden_layers},
    )
    callback = FirstOptimal()
    start = time.perf_counter()
    model.learn(total_timesteps=10**9, callback=callback)
    return {"episodes": callback.first or callback.episodes, "reached": callback.first is not None,
            "wall_s": time.perf_counter() - start, "model": model}
