#!/usr/bin/env python3
"""The DDPG fidelity tables of docs/training.md, from the committed runs.

    python3 scripts/ddpg_fidelity_table.py

Reads `metrics.csv` of every seed in `results/runs/ddpg-fidelity/` (the
actor reading normalised observations, before stop 23) and
`results/runs/ddpg-fidelity-raw-actor/` (the reference's raw input), and
prints for each the test return per seed at 4e4, 6e4, 8e4 and 1e5 steps
and the statistics over seeds at 1e5 (the standard deviation is the
population one, over the seeds run).
"""

import csv
import os
import statistics

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "results", "runs")
STEPS = (40000, 60000, 80000, 100000)


def returns(run):
    with open(run) as f:
        return {int(r["env_steps"]): float(r["eval_return"]) for r in csv.DictReader(f)}


def table(name):
    base = os.path.join(ROOT, name)
    seeds = sorted(
        int(d.split("-")[1]) for d in os.listdir(base) if d.startswith("seed-")
    )
    print(f"{name}:\n")
    print("| seed | test return at 4e4 | 6e4 | 8e4 | 1e5 |\n|---|---|---|---|---|")
    final, mid = [], []
    for s in seeds:
        r = returns(os.path.join(base, f"seed-{s}", "metrics.csv"))
        print(f"| {s} | " + " | ".join(f"{r[k]:.1f}" for k in STEPS) + " |")
        final.append(r[100000])
        mid.append(r[60000])
    n = len(final)
    print(
        f"\nseeds {n}: at 1e5 median {statistics.median(final):.1f}, "
        f"mean {statistics.mean(final):.1f}, standard deviation "
        f"{statistics.pstdev(final):.1f}, {sum(v > 900 for v in final)} of {n} above 900, "
        f"lowest {min(final):.1f}; {sum(v > 400 for v in mid)} of {n} past 400 at 6e4\n"
    )


if __name__ == "__main__":
    table("ddpg-fidelity")
    table("ddpg-fidelity-raw-actor")
