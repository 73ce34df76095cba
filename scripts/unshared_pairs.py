"""How an unshared NCAP's 30 weights moved: which ones trained as pairs.

    python3 scripts/unshared_pairs.py results/experiments/GRID/BUDGET/unshared

Reads every finished seed of an unshared, sign-constrained NCAP cell
(`seed-*/final.json` and `seed-*/weights.json`, swim task) and prints, per
seed, how far apart each module side's B-neuron weight (`w_osc` at the head,
`w_prop` behind it) and that side's `w_ipsi` ended (the largest gap of the
ten pairs, raw weights), each pair's effective gain `w_b * w_ipsi` by
module (dorsal/ventral), the module sides whose muscle can no longer move
(a gain of 0: an effective weight at 0), how far any `w_contra` moved from
its initial -1, and the delivered policy's return.

Why it matters. A side's B-neuron excites only its own muscle (the other
muscle it drives below 0, where the clamp is flat), and in the swim circuit
the other B-neuron of the module is 0 whenever this one's input is
positive, so the muscle is `f(w_ipsi * f(w_b * x))`: a gradient reaches the
two weights as `f' * w_ipsi * x` and `f' * w_b * x`, equal whenever the
weights are (`without_sharing_a_b_neuron_weight_and_its_ipsi_learn_as_one`
in host-sim/crates/ncap-train/src/rl/ncap_actor.rs). From the constant
initialisation every pair starts at 1, so under PPO or DDPG each pair stays
equal, up to float rounding, and the unshared circuit trains ten gains
(`w_contra` never learns, as with sharing). ES perturbs each weight on its
own, so its pairs part.
"""

from __future__ import annotations

import json
import os
import sys

from sign_patterns import finished_seeds


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    cell = sys.argv[1]
    finals = finished_seeds(cell)
    if not finals:
        print(f"{cell}: no finished seed (no seed-*/final.json)", file=sys.stderr)
        return 1
    print(
        "| seed | largest gap, w_b vs w_ipsi | gains w_b·w_ipsi by module (d/v) "
        "| silent module sides | largest move of w_contra | return |"
    )
    print("|---|---|---|---|---|---|")
    for final_path in finals:
        seed_dir = os.path.dirname(final_path)
        with open(final_path) as f:
            final = json.load(f)
        with open(os.path.join(seed_dir, "weights.json")) as f:
            weights = json.load(f)
        policy = weights.get("policy", {})
        if (policy.get("kind"), policy.get("sharing"), policy.get("signs")) != (
            "ncap",
            "unshared",
            "constrained",
        ):
            print(f"{seed_dir}: not an unshared, sign-constrained NCAP", file=sys.stderr)
            return 1
        names = weights.get("param_names") or []
        raw = dict(zip(names, weights.get("params") or []))
        eff = dict(zip(names, weights.get("effective") or []))
        joints = weights.get("joints")
        if not isinstance(joints, int) or len(raw) != 6 * joints or len(eff) != len(raw):
            print(f"{seed_dir}: expected the swim circuit's 6N weights", file=sys.stderr)
            return 1
        gap, gains, silent = 0.0, [], []
        for m in range(joints):
            b = "osc" if m == 0 else "prop"
            pair = []
            for side in ("d", "v"):
                wb, wi = f"{b}[{side}]@{m}", f"ipsi[{side}]@{m}"
                gap = max(gap, abs(raw[wb] - raw[wi]))
                gain = eff[wb] * eff[wi]
                pair.append(f"{gain:.2f}")
                if gain == 0.0:
                    silent.append(f"{m}{side}")
            gains.append("/".join(pair))
        contra = max(abs(v + 1.0) for n, v in raw.items() if n.startswith("contra"))
        row = [
            str(final["seed"]),
            f"{gap:.1e}",
            " ".join(gains),
            ", ".join(silent) or "none",
            f"{contra:.1e}",
            f"{final['mean_return']:.1f}",
        ]
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
