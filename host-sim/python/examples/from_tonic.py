"""A controller trained with the reference's PyTorch code, brought here.

    python from_tonic.py CHECKPOINT.pt [--joints N] [--out weights.json] [--bake weights.rs]

Reads a Tonic checkpoint of the reference's NCAP swimmer or MLP actor
(`Agent.save` writes `model.state_dict()`; PyTorch is not needed), evaluates
it on 5 episodes, and writes it as our weights file and, for NCAP, as the
Rust constants the firmware links (`ncap bake`). For example, with this
repository's fixture:

    python from_tonic.py host-sim/tests/fixtures/tonic/ncap-ddpg.pt --out imported.json --bake imported.rs
"""

import argparse

import numpy as np

import ncap

parser = argparse.ArgumentParser()
parser.add_argument("checkpoint")
parser.add_argument("--joints", type=int, help="for a bare SwimmerModule's shared weights")
parser.add_argument("--out", default="imported.json")
parser.add_argument("--bake", help="also write the firmware's constants (NCAP)")
args = parser.parse_args()

controller = ncap.Controller.from_tonic(args.checkpoint, joints=args.joints)
print(controller)
env = ncap.SwimmerEnv(
    joints=controller.joints, task=controller.task, time_feature=controller.time_feature
)
returns = []
for seed in range(5):
    obs, _ = env.reset(seed=seed)
    controller.reset()
    total, truncated = 0.0, False
    while not truncated:
        obs, reward, _, truncated, _ = env.step(controller.act(obs))
        total += reward
    returns.append(total)
print(f"mean return over 5 episodes: {np.mean(returns):.3f}")
controller.save(args.out)
print(f"weights file: {args.out}")
if args.bake:
    if controller.kind != "ncap":
        raise SystemExit("only NCAP bakes into the firmware's constants")
    ncap.bake(args.out, args.bake)
    print(f"firmware constants: {args.bake}")
