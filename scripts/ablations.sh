#!/usr/bin/env bash
# The paper's ES comparisons (Figures 4 and 7), one command each, at the
# paper's settings (population 256, sigma 0.02, Adam 0.01, L2 0.005, 5e7
# environment steps; about 40 minutes each on 2 cores here).
#
#   scripts/ablations.sh [SEED] [BUDGET]      e.g. scripts/ablations.sh 0 5e7
#
# Each run writes runs/<name>-seed<SEED>/ (weights.json, metrics.csv,
# learning_curve.png, checkpoint.json); an interrupted run continues with
# `ncap train es --resume runs/<name>-seed<SEED>`.
set -euo pipefail
cd "$(dirname "$0")/.."
seed=${1:-0}
budget=${2:-5e7}
cargo build --release -q --workspace --bin ncap
ncap=target/release/ncap
run() {
    local name=$1; shift
    local dir="runs/$name-seed$seed"
    if [ -f "$dir/checkpoint.json" ]; then
        "$ncap" train es --resume "$dir"
    else
        "$ncap" train es --seed "$seed" --env-steps "$budget" --out "$dir" "$@"
    fi
}
# NCAP and its ablations (Figure 7A).
run ncap                     --sharing shared   --signs constrained   --init constant
run ncap-unshared            --sharing unshared --signs constrained   --init constant
run ncap-unconstrained       --sharing shared   --signs unconstrained --init constant
run ncap-uniform-init        --sharing shared   --signs constrained   --init uniform
run ncap-unshared-unconstrained-uniform --sharing unshared --signs unconstrained --init uniform
# MLP baselines of several sizes (Figure 4).
run mlp-2-2     --policy mlp --hidden 2,2     --activation tanh
run mlp-64-64   --policy mlp --hidden 64,64   --activation tanh
run mlp-256-256 --policy mlp --hidden 256,256 --activation relu
