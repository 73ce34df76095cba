"""Stable-Baselines3 PPO on ncap/Swimmer-v0 (needs PyTorch: not run in CI).

    pip install stable-baselines3
    python sb3_ppo.py [--steps 1000000] [--seed 0] [--out sb3-ppo.csv]

Writes the learning curve (env steps, mean test return of the
deterministic policy over 5 episodes) as CSV. The environment has the time
feature, as the reference's RL policies read it.
"""

import argparse
import csv

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback

import ncap

parser = argparse.ArgumentParser()
parser.add_argument("--steps", type=int, default=1_000_000)
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--every", type=int, default=50_000)
parser.add_argument("--out", default="sb3-ppo.csv")
args = parser.parse_args()


def test_return(model: PPO) -> float:
    env = ncap.SwimmerEnv(time_feature=True)
    returns = []
    for k in range(5):
        obs, _ = env.reset(seed=10_000 + k)
        total, truncated = 0.0, False
        while not truncated:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, _, truncated, _ = env.step(action)
            total += reward
        returns.append(total)
    return float(np.mean(returns))


class Curve(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.rows: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        if self.num_timesteps % args.every == 0:
            self.rows.append((self.num_timesteps, test_return(self.model)))
            print(self.rows[-1])
        return True


env = gym.make("ncap/Swimmer-v0", time_feature=True)
model = PPO("MlpPolicy", env, seed=args.seed, verbose=0)
curve = Curve()
model.learn(total_timesteps=args.steps, callback=curve)
with open(args.out, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["env_steps", "test_return"])
    w.writerows(curve.rows)
print(f"curve: {args.out}")
