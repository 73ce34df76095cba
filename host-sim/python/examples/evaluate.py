"""Evaluate a controller on the swimmer, as `ncap eval` does (same returns).

    python evaluate.py [WEIGHTS.json] [--episodes K] [--joints N]

Without a weights file: NCAP at its initial weights, which swims before any
training.
"""

import argparse

import numpy as np

import ncap

parser = argparse.ArgumentParser()
parser.add_argument("weights", nargs="?")
parser.add_argument("--episodes", type=int, default=10)
parser.add_argument("--joints", type=int)
args = parser.parse_args()

controller = ncap.Controller.load(args.weights) if args.weights else ncap.Controller.initial()
if args.joints and args.joints != controller.joints:
    controller = controller.adapt(args.joints)  # NCAP transfers to other bodies
env = ncap.SwimmerEnv(
    joints=controller.joints, task=controller.task, time_feature=controller.time_feature
)
returns = []
for seed in range(args.episodes):
    obs, _ = env.reset(seed=seed)
    controller.reset()
    total, truncated = 0.0, False
    while not truncated:
        obs, reward, _, truncated, _ = env.step(controller.act(obs))
        total += reward
    returns.append(total)
    print(f"episode {seed}: return {total:.3f}")
print(f"{controller.label}: mean {np.mean(returns):.3f} ± {np.std(returns):.3f}")
