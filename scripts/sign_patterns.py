"""Which units of a trained NCAP can ever fire, and how far its head swings.

    python3 scripts/sign_patterns.py results/experiments/GRID/BUDGET/CELL
    python3 scripts/sign_patterns.py results/runs/RUN

Reads every finished seed of a shared-weight NCAP cell (`seed-*/final.json`
and `seed-*/weights.json`) and prints, per seed, the four raw weights, which
units are silent for good, the head's amplitude and the delivered policy's
return. A single run's folder (`weights.json`, no seeds) gives one row, its
seed and return left blank (`ncap eval` measures the return).

Why it matters. Every input of the swim circuit is non-negative (the
oscillator's `od`, `ov` and the split joint angles `qd`, `qv`), and a unit is
`f(z) = clamp(z, 0, 1)`. A B-neuron has one input: the oscillator at the head
(`w_osc`), the previous joint everywhere else (`w_prop`). If that weight is
negative, `z <= 0` at every step whatever the body does, so the unit is 0
and its weight's gradient, `f'(z) * input`, is 0 at every step: at `z < 0`
because the clamp is flat there, at `z = 0` because the input is then 0. A
gradient method (PPO, DDPG) can therefore never turn such a weight round,
and the part of the circuit behind it stays silent however long it trains.
The same holds one layer on: a muscle neuron `md = f(w_ipsi*bd + w_contra*bv)`
with both weights negative is silent for good, and so is every action.
Without sign constraints each weight starts at +1 or -1 with probability
1/2, so a seed's sign draw alone decides most of what PPO or DDPG can learn.
(A weight of exactly 0 is not stuck: at `z = 0` the clamp passes the
gradient, as PyTorch's does.) ES perturbs the weights themselves and is not
bound by this, so for an ES run the column only reads its final weights.

The head's amplitude is its action while the oscillator's `od = 1`,
`f(w_ipsi * f(w_osc))` in effective weights (after the sign constraint, if
any). Once it is 1, the clamp is flat for both `w_osc` and the head's share
of `w_ipsi`, so a gradient method cannot lower it: PPO's constant-init seeds
mostly end there, the uniform-init ones well below
(`a_saturated_head_and_the_contralateral_weight_never_learn` in
host-sim/crates/ncap-train/src/rl/ncap_actor.rs).
"""

from __future__ import annotations

import glob
import json
import os
import sys


def clamp01(z: float) -> float:
    """The circuit's activation, `f(z) = clamp(z, 0, 1)` (0 for `z = -0.0`)."""
    return 0.0 if z <= 0.0 else min(z, 1.0)


def finished_seeds(cell: str) -> list[str]:
    """The `final.json` of every finished seed of the cell directory `cell`, in seed order."""
    return sorted(
        glob.glob(os.path.join(cell, "seed-*", "final.json")),
        key=lambda p: int(p.split("seed-")[-1].split(os.sep)[0]),
    )


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    cell = sys.argv[1]
    seeds = finished_seeds(cell)
    # (weights.json, final.json or None): a cell's seeds, or one run.
    runs = [(os.path.join(os.path.dirname(p), "weights.json"), p) for p in seeds]
    if not runs and os.path.isfile(os.path.join(cell, "weights.json")):
        runs = [(os.path.join(cell, "weights.json"), None)]
    if not runs:
        print(f"{cell}: no finished seed (no seed-*/final.json) and no weights.json", file=sys.stderr)
        return 1
    print(
        "| seed | prop | osc | ipsi | contra | silent for good under a gradient "
        "| head amplitude | return |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for weights_path, final_path in runs:
        seed_dir = os.path.dirname(weights_path)
        final = None
        if final_path is not None:
            with open(final_path) as f:
                final = json.load(f)
        with open(weights_path) as f:
            weights = json.load(f)
        policy = weights.get("policy", {})
        names = weights.get("param_names") or []
        if policy.get("kind") != "ncap" or policy.get("sharing") != "shared":
            print(f"{seed_dir}: not a shared-weight NCAP", file=sys.stderr)
            return 1
        if names != ["prop", "osc", "ipsi", "contra"]:
            print(f"{seed_dir}: expected the swim circuit's four weights", file=sys.stderr)
            return 1
        w = dict(zip(names, weights["params"]))
        effective = weights.get("effective")
        if not isinstance(effective, list) or len(effective) != len(names):
            print(f"{seed_dir}: expected four effective weights", file=sys.stderr)
            return 1
        e = dict(zip(names, effective))
        head = clamp01(e["ipsi"] * clamp01(e["osc"]))
        silent = []
        if w["osc"] < 0:
            silent.append("head (osc < 0)")
        if w["prop"] < 0:
            silent.append("body (prop < 0)")
        if w["ipsi"] < 0 and w["contra"] < 0:
            silent.append("muscles (ipsi, contra < 0)")
        row = [str(final["seed"]) if final else ""]
        row += [f"{w[n]:+.4f}" for n in ("prop", "osc", "ipsi", "contra")]
        row += [", ".join(silent) or "none", f"{head:.3f}"]
        row += [f"{final['mean_return']:.1f}" if final else ""]
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
