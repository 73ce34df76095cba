"""Environment steps per second from Python, measured side by side in one run.

    python host-sim/python/bench/env_rate.py [--seconds S]

Rows (random actions in [-1, 1], 5 joints, episodes of 1 000 steps):

* ``SwimmerEnv``: one environment, stepped from Python.
* ``SwimmerVecEnv``: ``cores x 8`` swimmers stepped on every core in Rust,
  counted in swimmer steps.
* ``dm_control``: the Control Suite's own swimmer (``suite.load("swimmer",
  "swimmer6")``), if installed (``pip install dm_control``): the
  environment ours matches.
* bare ``mj_step``: MuJoCo 2.2.2 alone (this repository's), 15 ``mj_step``
  calls per control step, on one core and on every core.

It prints each rate and the ratios the package is judged by: the vector
environment against the bare physics on all cores, and the single
environment against dm_control's. The machine is shared and noisy, so
rows alternate over several rounds and medians are reported.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

import ncap
from ncap import _native


def single_rate(seconds: float) -> float:
    env = ncap.SwimmerEnv()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(ncap.EPISODE_STEPS, 5))
    env.reset(seed=0)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            _, _, _, truncated, _ = env.step(a)
            steps += 1
        env.reset()
    return steps / (time.perf_counter() - t0)


def vector_rate(seconds: float, num_envs: int) -> float:
    env = ncap.SwimmerVecEnv(num_envs)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(64, num_envs, 5))
    env.reset(seed=0)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            env.step(a)
            steps += num_envs
    return steps / (time.perf_counter() - t0)


def dm_control_rate(seconds: float) -> float | None:
    try:
        from dm_control import suite
    except ImportError:
        return None
    env = suite.load("swimmer", "swimmer6", task_kwargs={"random": 0})
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    actions = rng.uniform(spec.minimum, spec.maximum, size=(ncap.EPISODE_STEPS, spec.shape[0]))
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.reset()
        for a in actions:
            env.step(a)
            steps += 1
    return steps / (time.perf_counter() - t0)


def bare_rate(seconds: float, threads: int) -> float:
    # Size the loop to about `seconds` from a short probe.
    probe = _native.bare_physics_rate(5, 2000, 1)
    steps = max(2000, int(probe * seconds))
    return _native.bare_physics_rate(5, steps, threads)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="per row and round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    num_envs = cores * 8
    rows: dict[str, list[float]] = {}
    for _ in range(args.rounds):
        measured = {
            "SwimmerEnv": single_rate(args.seconds),
            f"SwimmerVecEnv ({num_envs} swimmers, {cores} cores)": vector_rate(
                args.seconds, num_envs
            ),
            "bare mj_step, 1 core": bare_rate(args.seconds, 1),
            f"bare mj_step, {cores} cores": bare_rate(args.seconds, cores),
        }
        dm = dm_control_rate(args.seconds)
        if dm is not None:
            measured["dm_control swimmer6"] = dm
        for k, v in measured.items():
            rows.setdefault(k, []).append(v)
    median = {k: statistics.median(v) for k, v in rows.items()}
    print(f"{'environment':<40} {'steps/s':>12}")
    for k, v in median.items():
        print(f"{k:<40} {v:>12.0f}")
    vec = median[f"SwimmerVecEnv ({num_envs} swimmers, {cores} cores)"]
    bare_all = median[f"bare mj_step, {cores} cores"]
    print(f"\nSwimmerVecEnv / bare mj_step on {cores} cores: {vec / bare_all:.2f} (target >= 0.8)")
    print(f"SwimmerEnv / bare mj_step on 1 core: {median['SwimmerEnv'] / median['bare mj_step, 1 core']:.2f}")
    if "dm_control swimmer6" in median:
        ratio = median["SwimmerEnv"] / median["dm_control swimmer6"]
        print(f"SwimmerEnv / dm_control swimmer6: {ratio:.2f} (target >= 5)")
    else:
        print("dm_control not installed (pip install dm_control): its row is left out")


if __name__ == "__main__":
    main()
