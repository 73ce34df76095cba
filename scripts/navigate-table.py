#!/usr/bin/env python3
"""The navigate task's results table (README, docs/navigate.md), from the
committed runs and one evaluation, with nothing typed by hand:

    cargo build --release -p host-sim
    python3 scripts/navigate-table.py [--ncap target/release/ncap] [--budget quick] [--write]

With `--write` the table replaces the one between the `navigate-table`
markers of README.md and docs/navigate.md (`tests/tests/navigate.rs`
checks that what they show is what the committed runs give).

For N = 5 (`swimmer6`) and N = 14 (`swimmer15`) it prints one Markdown row
per controller: NCAP with the fixed steering law at its initial weights
(`ncap eval --task navigate`, episode seeds 0-9: mean and standard
deviation over the episodes); then each trained cell of
`experiments/navigate-swimmer{6,15}.json` (each training seed's final
return is its mean over episode seeds 0-9; mean and standard deviation over
the training seeds, ddof = 0). The published PPO figure is quoted beside
them with its source. Standard library only.
"""

import argparse
import glob
import json
import os
import statistics
import subprocess
import sys

EXPERIMENTS = [(5, "navigate-swimmer6", "158 ± 10"), (14, "navigate-swimmer15", "132 ± 1")]


def mean_std(xs):
    return statistics.fmean(xs), statistics.pstdev(xs)


def fixed_law(ncap, joints):
    out = subprocess.check_output(
        [ncap, "eval", "--task", "navigate", "--joints", str(joints), "--episodes", "10", "--json"]
    )
    return mean_std(json.loads(out)["returns"])


def grouped(n):
    """An integer with thin groups of three digits: 960 000."""
    return f"{n:,}".replace(",", " ")


def cells(name, budget):
    exp = json.load(open(f"experiments/{name}.json"))
    for cell in exp["cells"]:
        finals = []
        params = steps = None
        for path in sorted(glob.glob(f"docs/experiments/{name}/{budget}/{cell['name']}/seed-*/final.json")):
            f = json.load(open(path))
            finals.append((f["seed"], f["mean_return"]))
            params, steps = f["params"], f["env_steps"]
        yield f"{cell['label']}, {cell['algorithm'].upper()}", params, sorted(finals), steps


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ncap", default="target/release/ncap")
    ap.add_argument("--budget", default="quick")
    ap.add_argument("--write", action="store_true", help="update README.md and docs/navigate.md")
    args = ap.parse_args()
    os.chdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    rows = []
    print = rows.append  # noqa: A001  (collect the rows, then print or write them)
    print("| N | controller | params | trained | seeds | return (mean ± std) |")
    print("|---|---|---|---|---|---|")
    for joints, name, ppo in EXPERIMENTS:
        m, s = fixed_law(args.ncap, joints)
        print(f"| {joints} | NCAP + fixed steering law, initial weights | 9 | no | episodes 0–9 | {m:.1f} ± {s:.1f} |")
        for label, params, finals, steps in cells(name, args.budget):
            if not finals:
                continue
            m, s = mean_std([r for _, r in finals])
            seeds = [k for k, _ in finals]
            if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1)):
                span = f"{seeds[0]}–{seeds[-1]}"
            else:
                span = ", ".join(map(str, seeds))
            print(f"| {joints} | {label} | {params} | {grouped(steps)} steps | {span} | {m:.1f} ± {s:.1f} |")
        print(f"| {joints} | PPO, MLP (published: CleanRL, other code) | — | 1e6 steps | 10 seeds | {ppo} |")
    table = "\n".join(rows)
    if not args.write:
        sys.stdout.write(table + "\n")
        return 0
    for doc in ["README.md", "docs/navigate.md"]:
        text = open(doc).read()
        head, rest = text.split("<!-- navigate-table -->\n", 1)
        _, tail = rest.split("<!-- /navigate-table -->", 1)
        open(doc, "w").write(f"{head}<!-- navigate-table -->\n{table}\n<!-- /navigate-table -->{tail}")
        sys.stdout.write(f"updated {doc}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
