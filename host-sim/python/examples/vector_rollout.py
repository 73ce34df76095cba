"""Roll out random actions in many swimmers at once, stepped in Rust threads.

    python vector_rollout.py [--num-envs 16] [--steps 3000]
"""

import argparse
import time

import gymnasium as gym
import numpy as np

import ncap  # noqa: F401  (registers ncap/Swimmer-v0)

parser = argparse.ArgumentParser()
parser.add_argument("--num-envs", type=int, default=16)
parser.add_argument("--steps", type=int, default=3000)
args = parser.parse_args()

envs = gym.make_vec(
    "ncap/Swimmer-v0", num_envs=args.num_envs, vectorization_mode="vector_entry_point"
)
obs, _ = envs.reset(seed=0)
rng = np.random.default_rng(0)
returns, finished = np.zeros(args.num_envs), []
t0 = time.perf_counter()
for _ in range(args.steps):
    obs, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
    returns += rewards
    for i in np.flatnonzero(truncated | terminated):
        finished.append(returns[i])
        returns[i] = 0.0  # next-step autoreset: the next step starts a new episode
elapsed = time.perf_counter() - t0
print(f"{args.num_envs * args.steps / elapsed:.0f} swimmer steps/s")
print(f"{len(finished)} episodes finished, mean random-action return {np.mean(finished):.2f}")
