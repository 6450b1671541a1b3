"""Stable-Baselines3's DQN on our environment: the anchor that bench_deep.py measures beside ours.

SB3 lives in the benchmark's environment only (``pip install stable-baselines3``),
never in the package. Two configurations, each read back after the run (see
docs/learners.md, "The SB3 anchor", for why each is fair):

* ``sb3-ours``: our ``[learn.network]`` sizes, buffer, batch, target period,
  learning rate, discount, and our epsilon schedule per episode;
* ``sb3-zoo``: RL Zoo's tuned entry for Acrobot-v1 and LunarLander-v3 (the same
  entry), with the scene's discount; its epsilon decays over the Zoo's 12,000
  steps and training runs to the episode budget, as ours does.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

# RL Zoo (DLR-RM/rl-baselines3-zoo) hyperparams/dqn.yml at commit 22e3ff2450fd92033f7f032915e1f64894a09584
# (2026-04-23): the Acrobot-v1 and LunarLander-v3 entries, identical, tuned for small discrete tasks
# with a low-dimensional observation. gamma is replaced by the scene's discount: the task defines it.
ZOO_COMMIT = "22e3ff2450fd92033f7f032915e1f64894a09584"
ZOO_ENTRY = {
    "n_timesteps": 100_000, "learning_rate": 6.3e-4, "batch_size": 128, "buffer_size": 50_000,
    "learning_starts": 0, "target_update_interval": 250, "train_freq": 4, "gradient_steps": -1,
    "exploration_fraction": 0.12, "exploration_final_eps": 0.1, "net_arch": [256, 256],
}
CONFIGS = ("sb3-ours", "sb3-zoo")
OPEN_ENDED = 10**9  # total_timesteps: never reached, the episode budget (the callback) ends every run


@dataclasses.dataclass
class EpsilonLog:
    """The exploration rate SB3 actually used, read back at each episode's first step."""

    points: list[tuple[int, int, float]] = dataclasses.field(default_factory=list)  # (episode, timestep, epsilon)

    def summary(self, marks: tuple[int, ...] = (1, 1_000, 3_000, 10_000)) -> str:
        if not self.points:
            return "epsilon: no episode ran"
        shown = []
        for mark in marks:
            hit = [p for p in self.points if p[0] >= mark]
            if hit:
                episode, step, eps = hit[0]
                shown.append(f"{eps:.3f} at episode {episode:,} (step {step:,})")
        last = self.points[-1]
        shown.append(f"{last[2]:.3f} at the last, episode {last[0]:,} (step {last[1]:,})")
        return "epsilon read back: " + "; ".join(shown)


def greedy_episode(model: Any, env: Any, layout: int | None, max_actions: int) -> tuple[bool, int, float]:
    """SB3's greedy policy (``predict(deterministic=True)``) walked through the exact model
    from a layout's start: (succeeded, actions, return)."""
    code = env.start_obs if layout is None else env.layout_start_obs(layout)
    total, n, t = 0.0, 0, None
    for n in range(1, max_actions + 1):
        action, _ = model.predict(env.observe(code), deterministic=True)
        t = env.transition(code, int(action))
        total += t.reward
        if t.terminated:
            break
        code = t.obs
    return bool(t is not None and t.terminated and t.success), n, total


def sb3_first_optimal(env: Any, optima: Any, training_layouts: Any, seed: int, budget: int, config: str,
                      network: Any, discount: float, epsilon_for: Any, check_every: int = 1) -> dict[str, Any]:
    """Train SB3's DQN until its greedy policy is optimal on every training layout, or
    ``budget`` episodes (and, for the Zoo's entry, its step budget) have run."""
    import torch
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    several = len(env.layouts) > 1
    log = EpsilonLog()

    def greedy_optimal(model: Any) -> bool:
        for k in training_layouts:
            opt = optima[k]
            ok, n, total = greedy_episode(model, env, k if several else None, opt.least_actions)
            if not (ok and n == opt.least_actions and total >= opt.best_return):
                return False
        return True

    class FirstOptimal(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.episodes = 0
            self.first: int | None = None
            self.episode_started = True

        def _on_step(self) -> bool:
            if self.episode_started:  # the rate this step was chosen with
                log.points.append((self.episodes + 1, self.num_timesteps, float(self.model.exploration_rate)))
                self.episode_started = False
            for done in self.locals["dones"]:
                if done:
                    self.episodes += 1
                    self.episode_started = True
                    current["episode"] = self.episodes + 1
                    current["began_at"] = self.num_timesteps  # the step the next episode begins on (our opening)
                    if self.episodes % check_every == 0 and greedy_optimal(self.model):
                        self.first = self.episodes
                        return False
            return self.episodes < budget

    current = {"episode": 1, "began_at": 0}
    if config == "sb3-ours":
        kwargs = dict(
            learning_rate=network.learn_rate, buffer_size=network.replay_size, learning_starts=network.learning_starts,
            batch_size=network.batch_size, train_freq=network.train_every, target_update_interval=network.target_update,
            max_grad_norm=network.max_grad_norm, policy_kwargs={"net_arch": [network.hidden_units] * network.hidden_layers},
        )
        total_timesteps = OPEN_ENDED  # the episode budget ends it; epsilon follows our schedule per episode
    elif config == "sb3-zoo":
        z = ZOO_ENTRY
        kwargs = dict(
            learning_rate=z["learning_rate"], buffer_size=z["buffer_size"], learning_starts=z["learning_starts"],
            batch_size=z["batch_size"], train_freq=z["train_freq"], gradient_steps=z["gradient_steps"],
            target_update_interval=z["target_update_interval"], exploration_final_eps=z["exploration_final_eps"],
            policy_kwargs={"net_arch": list(z["net_arch"])},
            # the Zoo's decay, 0.12 of its 100,000 steps (12,000 steps), kept in steps; the episode budget ends the run
            exploration_fraction=z["exploration_fraction"] * z["n_timesteps"] / OPEN_ENDED,
        )
        total_timesteps = OPEN_ENDED
    else:
        raise ValueError(f"unknown SB3 configuration {config!r} (known: {', '.join(CONFIGS)})")
    model = DQN("MlpPolicy", env, seed=seed, device="cpu", gamma=discount, **kwargs)
    if config == "sb3-ours":
        # our schedule per episode, raised by [learn.network]'s opening as dqn raises it
        model.exploration_schedule = lambda _progress: network.opened(epsilon_for(current["episode"]), current["began_at"])
        model.exploration_rate = network.opened(epsilon_for(1), 0)  # SB3 starts at 0 and sets the rate after the first step
    callback = FirstOptimal()
    start = time.perf_counter()
    model.learn(total_timesteps=total_timesteps, callback=callback)
    return {"episodes": callback.first or callback.episodes, "reached": callback.first is not None,
            "steps": int(model.num_timesteps), "wall_s": time.perf_counter() - start, "model": model, "epsilon": log}
