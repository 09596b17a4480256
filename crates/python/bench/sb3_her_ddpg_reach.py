"""Stable-Baselines3's HER example with DDPG, as a new user would try it on herd: the
FetchReach recipe with only the environment id changed to herd/Reach-v0.

The model is SB3's documented HER set-up (`HerReplayBuffer` with `n_sampled_goal=4`,
`goal_selection_strategy="future"`, `MultiInputPolicy`) with the RL Zoo's FetchReach
hyperparameters (gamma 0.95, learning rate 1e-3, batch 256, buffer 1e6, 1,000 random steps,
Gaussian action noise 0.1, networks of 64 x 64, 20,000 steps). Prints the success rate of
20 deterministic episodes every `--every` steps and of 100 at the end. Outside CI (needs
torch and SB3); torch runs on one thread.

Usage: python sb3_her_ddpg_reach.py [--steps 20000] [--every 1000] [--seed 0]
"""
import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DDPG, HerReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise

import herd  # noqa: F401  (registers herd/Reach-v0)

ENV_ID = "herd/Reach-v0"  # the only change from the FetchReach example ("FetchReach-v4")


def success_rate(model, episodes=100, seed=10_000):
    env = gym.make(ENV_ID)
    successes = 0
    for e in range(episodes):
        obs, _ = env.reset(seed=seed + e)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        successes += info["is_success"]
    return successes / episodes


class Evaluate(BaseCallback):
    def __init__(self, every, start):
        super().__init__()
        self.every, self.start = every, start

    def _on_step(self):
        if self.num_timesteps % self.every == 0:
            rate = success_rate(self.model, episodes=20)
            print(f"steps {self.num_timesteps}: success {rate:.2f} ({time.time() - self.start:.0f} s)", flush=True)
        return True


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--every", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = gym.make(ENV_ID)
    n_actions = env.action_space.shape[0]
    model = DDPG(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        action_noise=NormalActionNoise(np.zeros(n_actions), 0.1 * np.ones(n_actions)),
        learning_starts=1000,
        buffer_size=1_000_000,
        batch_size=256,
        gamma=0.95,
        learning_rate=1e-3,
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=args.seed,
        verbose=0,
    )
    start = time.time()
    model.learn(args.steps, callback=Evaluate(args.every, start))
    print(f"final: success {success_rate(model):.2f} over 100 episodes after {args.steps} steps, {time.time() - start:.0f} s")


if __name__ == "__main__":
    main()
