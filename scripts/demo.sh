#!/usr/bin/env bash
# make demo: the main job, end to end, in a few minutes on 2 cores.
# Evaluate NCAP at its initial weights, train it with ES and with PPO, bake
# the result for firmware, evaluate it again, transfer it to other body
# lengths, and draw it.
set -euo pipefail
cd "$(dirname "$0")/.."
NCAP=target/release/ncap
OUT=out
POP=${DEMO_POPULATION:-64}
GENS=${DEMO_GENERATIONS:-20}
PPO_STEPS=${DEMO_PPO_STEPS:-49152}

cargo build --release -q --workspace --bin ncap
mkdir -p "$OUT"
rm -rf "$OUT/es" "$OUT/ppo"

echo "== 1. NCAP at its initial weights (4 parameters), N = 5, 10 seeds"
$NCAP eval --episodes 10 --json > "$OUT/eval-initial.json"
$NCAP eval --episodes 10 | tail -1

echo "== 2. ES training: population $POP, $GENS generations (the paper uses 256 and 5e7 steps)"
$NCAP train es --population "$POP" --generations "$GENS" --seed 0 --out "$OUT/es"

echo "== 2b. PPO training: the paper's settings, $PPO_STEPS steps (the paper uses 5e6)"
$NCAP train ppo --env-steps "$PPO_STEPS" --seed 0 --out "$OUT/ppo"
$NCAP eval --weights "$OUT/ppo/weights.json" --episodes 10 --json > "$OUT/eval-ppo.json"
$NCAP curves "$OUT/es" "$OUT/ppo" --out "$OUT/curves.png"

echo "== 3. the ES-trained controller, same 10 seeds"
$NCAP eval --weights "$OUT/es/weights.json" --episodes 10 --json > "$OUT/eval-trained.json"
$NCAP eval --weights "$OUT/es/weights.json" --episodes 10 | tail -1

echo "== 4. bake for firmware"
$NCAP bake "$OUT/es/weights.json" --out "$OUT/weights.rs"

echo "== 5. zero-shot transfer of the trained controller to N = 3..13"
$NCAP transfer --weights "$OUT/es/weights.json" --joints 3..13 --episodes 5 --plot "$OUT/transfer.png"

echo "== 6. pictures and a full trace"
$NCAP render --weights "$OUT/es/weights.json" --steps 333 --out "$OUT/swim.gif"
$NCAP trace --weights "$OUT/es/weights.json" --out "$OUT/trace.csv"

echo "== 7. the committed firmware (baked from the paper-budget run) in the loop, under QEMU"
(cd firmware-example && cargo build --release -q)
$NCAP hil --seed 0 | tee "$OUT/hil.txt"

echo "== 8. navigate (the Control Suite's target reaching): NCAP with its fixed steering law, then the trained navigator steering on the firmware"
$NCAP eval --task navigate --episodes 10 | tail -1
$NCAP render --weights results/experiments/navigate-swimmer6/quick/ncap/seed-0/weights.json --seed 3 --steps 700 --out "$OUT/navigate.gif"
$NCAP hil --task navigate --seed 0 --weights results/experiments/navigate-swimmer6/quick/ncap/seed-0/weights.json | tee "$OUT/hil-navigate.txt"

before=$(sed 's/.*"mean_return":\([0-9.]*\).*/\1/' "$OUT/eval-initial.json" | cut -c1-7)
after=$(sed 's/.*"mean_return":\([0-9.]*\).*/\1/' "$OUT/eval-trained.json" | cut -c1-7)
ppo=$(sed 's/.*"mean_return":\([0-9.]*\).*/\1/' "$OUT/eval-ppo.json" | cut -c1-7)
cat <<SUMMARY

== summary
mean return over 10 seeds: initial $before -> ES $after, PPO $ppo (max 1000)
$OUT/es/weights.json        ES-trained weights (raw, effective, provenance)
$OUT/es/metrics.csv         per-generation metrics; $OUT/es/learning_curve.png
$OUT/ppo/                   the PPO run: weights.json, metrics.csv, learning_curve.png
$OUT/curves.png             ES and PPO learning curves on one env-steps axis
$OUT/weights.rs             the weights baked as ncap-core constants
$OUT/transfer.png           return against body length (Figure 6)
$OUT/swim.gif               top-down animation; $OUT/swim-activity.png unit activities
$OUT/trace.csv              every step: angles, actions, reward, every unit
$OUT/hil.txt                firmware-in-the-loop return vs host-only: $(tail -1 "$OUT/hil.txt" | sed 's/^ *//')
$OUT/navigate.gif           a trained navigator reaching its target; $OUT/navigate-steering.png bearing and commands
$OUT/hil-navigate.txt       the navigator on the firmware: $(tail -1 "$OUT/hil-navigate.txt" | sed 's/^ *//')
SUMMARY
