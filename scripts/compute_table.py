"""The compute table: core-hours per grid and budget, from the committed runs.

    python3 scripts/compute_table.py [--machines K]

Reads every committed `results/experiments/GRID/BUDGET/CELL/seed-*/final.json`
and the grid files `experiments/GRID.json` (cells, seeds, budgets). A run's
core-seconds are its `cpu_seconds` where it has them: the CPU time of the
process that trained it, summed over its sessions, recorded since stop 27
for a run trained alone in its process (`--jobs 1`) from its start.
Otherwise they are its `wall_seconds`, the wall time summed over its
sessions on one thread: an upper bound, since the niced runners waited
while builds and tests ran, and a runner paused for a CI run still aged
(a plateau PPO NCAP run: 105 min of wall time, where the same cell's
CPU-timed runs need about 12 min of CPU).

For each grid and budget it prints the seeds finished (and how many of them
are CPU-timed), the core-hours they took, and the core-hours of the whole
grid (every cell of its own, times its seeds): measured cells at their mean
per seed (over their CPU-timed seeds where there are any); a cell without a
finished seed at this budget scaled from the same cell at another budget
by the ratio of environment steps (marked ~); a cell never run at the
same trainer's mean seconds per environment step over every finished run
(marked ≈, the roughest: network sizes differ); a trainer never run is
left out (marked ?). Then what the whole grid takes on this 2-core machine, and
with `--shard` (or ES under MPI) on K such machines.

A budget whose runs are another budget's (`"runs_of"`: ES's paper budget is
its plateau one) reads that budget's runs, and its row says so; each
budget's total counts it, and the last row counts every run once.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import statistics
from collections import defaultdict

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
# Environment steps when a budget leaves them to the trainer's default
# (ES: the paper's population 256 for 5e7 steps; PPO and DDPG: 5e6).
DEFAULT_STEPS = {"es": 5e7, "ppo": 5e6, "ddpg": 5e6}
EPISODE_STEPS = 1000


def run_steps(fields: dict, algorithm: str) -> float:
    """The environment steps of a run configured with `fields` (over the
    trainer's defaults)."""
    if fields.get("env_steps"):
        return float(fields["env_steps"])
    if algorithm == "es" and fields.get("generations"):
        return float(fields.get("population", 256) * fields["generations"] * EPISODE_STEPS)
    return DEFAULT_STEPS[algorithm]


def cell_steps(exp: dict, budget_name: str, cell: dict) -> float:
    """A cell's environment steps under a budget: the budget's fields for its
    trainer, then the cell's own, then the cell's under that budget (where a
    cell still rising at its budget's end is lengthened), as the runner
    layers them."""
    algorithm = cell["algorithm"]
    fields = dict(exp["budgets"][budget_name].get(algorithm, {}))
    fields.update(cell.get("config") or {})
    fields.update(cell.get("budgets", {}).get(budget_name, {}).get("config", {}))
    return run_steps(fields, algorithm)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--machines", type=int, default=8, help="K for the sharded column")
    args = parser.parse_args()
    cores = 2
    # (grid, budget, cell) -> per-seed core-seconds of finished seeds
    done: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    # (grid, budget, cell) -> the CPU-timed ones among them
    timed: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    # trainer -> seconds per environment step of every finished run
    per_step: dict[str, list[float]] = defaultdict(list)
    for f in glob.glob(os.path.join(ROOT, "results/experiments/*/*/*/seed-*/final.json")):
        parts = f.split(os.sep)
        grid, budget, cell = parts[-5], parts[-4], parts[-3]
        final = json.load(open(f))
        cpu, wall = final.get("cpu_seconds"), final.get("wall_seconds")
        seconds = cpu if isinstance(cpu, (int, float)) else wall
        if isinstance(seconds, (int, float)) and seconds == seconds:
            done[(grid, budget, cell)].append(float(seconds))
            if isinstance(cpu, (int, float)):
                timed[(grid, budget, cell)].append(float(cpu))
            if final.get("env_steps"):
                per_step[final["algorithm"]].append(float(seconds) / final["env_steps"])

    def per_seed_seconds(key: tuple[str, str, str]) -> float:
        """A cell's core-seconds per seed: the mean over its CPU-timed seeds
        where it has any (the wall times beside them overstate), else over
        every seed."""
        return statistics.mean(timed.get(key) or done[key])

    grids = [json.load(open(g)) for g in sorted(glob.glob(os.path.join(ROOT, "experiments/*.json")))]
    rows = []
    for exp in grids:
        grid, seeds = exp["name"], exp["seeds"]
        own = [c for c in exp["cells"] if "runs_of" not in c]
        for budget_name, budget in exp["budgets"].items():
            n_done, n_timed, hours_done, total, marks = 0, 0, 0.0, 0.0, set()
            held = budget.get("runs_of", budget_name)
            for c in own:
                walls = done.get((grid, held, c["name"]), [])
                n_done += len(walls)
                n_timed += len(timed.get((grid, held, c["name"]), []))
                hours_done += sum(walls) / 3600
                steps = cell_steps(exp, budget_name, c)
                if walls:
                    total += per_seed_seconds((grid, held, c["name"])) * seeds / 3600
                    continue
                others = [
                    (per_seed_seconds((gg, b, cc)), cell_steps(exp, b, c))
                    for (gg, b, cc) in done
                    if gg == grid and cc == c["name"] and b in exp["budgets"]
                ]
                if others:
                    per_seed, at = max(others, key=lambda o: o[1])
                    total += per_seed * steps / at * seeds / 3600
                    marks.add("~")
                    continue
                # No run of this cell anywhere: the same trainer's mean
                # seconds per environment step over every finished run.
                rates = per_step.get(c["algorithm"], [])
                if rates:
                    total += statistics.mean(rates) * steps * seeds / 3600
                    marks.add("≈")
                else:
                    marks.add("?")
            label = budget_name if held == budget_name else f"{budget_name} (= {held}'s runs)"
            rows.append((grid, label, n_done, n_timed, len(own) * seeds, hours_done, total,
                         "".join(sorted(marks)), budget_name, held == budget_name))
    grid_rows = list(rows)
    every = [r for r in grid_rows if r[9]]
    for name in ("quick", "plateau", "paper"):
        sel = [r for r in grid_rows if r[8] == name]
        marks = "".join(sorted(set("".join(r[7] for r in sel))))
        rows.append(("**all grids**", name, *(sum(r[i] for r in sel) for i in range(2, 7)), marks))
    marks = "".join(sorted(set("".join(r[7] for r in every))))
    rows.append(("**all grids**", "every budget, each run once",
                 *(sum(r[i] for r in every) for i in range(2, 7)), marks))
    print(f"| grid | budget | seeds done | of them CPU-timed | core-h done | whole grid, core-h "
          f"| on 1 machine ({cores} cores) | on {args.machines} machines |")
    print("|---|---|---|---|---|---|---|---|")
    for grid, budget, n, n_timed, planned, h, total, marks, *_ in rows:
        m = f" {marks}" if marks else ""
        fmt = lambda x: f"{x:,.1f}".replace(",", " ")  # noqa: E731
        print(
            f"| {grid} | {budget} | {n}/{planned} | {n_timed} | {fmt(h)} | {fmt(total)}{m} "
            f"| {fmt(total / cores)} h{m} | {fmt(total / (cores * args.machines))} h{m} |"
        )


if __name__ == "__main__":
    main()
