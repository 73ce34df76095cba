#!/usr/bin/env bash
# The plateau runs of issue 22, in the order the claims need them: one
# runner, niced, single-threaded. Start one per core; runners share the
# grid through its locks, each taking the next (cell, seed) nobody holds,
# and every command is resumable, so a queue stopped anywhere restarts
# where it was.
#
#   scripts/plateau-queue.sh [path/to/ncap]
#
# Order: the cells that decide the plateau claims first. PPO's pairs, its
# ablations and sparsity cells; then DDPG; then PPO's paper budget (NCAP
# and MLP(256, 256) at 5e6 steps, which decides no plateau claim, so it
# waits for DDPG's first pass); then ES. Within a trainer the cells the
# issue wants 10 seeds of come first, then 5 seeds of the cells it wants at
# least 5 of, then those cells' remaining seeds.
set -uo pipefail
cd "$(dirname "$0")/.."
ncap="${1:-target/release/ncap}"
if [ ! -x "$ncap" ]; then
    cargo build --release --workspace --bin ncap
    ncap=target/release/ncap
fi
# A command that fails (a run that diverged, say) is reported and the
# queue goes on: its error is in the log, and the rest need not wait.
run() {
    nice -n 19 "$ncap" experiment run "experiments/$1.json" --budget "$2" \
        --jobs 1 --threads 1 "${@:3}" ||
        echo "plateau-queue: $* failed (exit $?)" >&2
}
run ppo-architectures plateau --cells ncap,mlp-256
run ppo-architectures plateau --cells mlp-64,mlp-2
run ppo-ablations plateau
run ppo-sparsity plateau
run ddpg-architectures plateau --cells ncap,mlp-256
run ddpg-architectures plateau --cells mlp-64,mlp-2 --seeds 0..5
run ddpg-ablations plateau --seeds 0..5
run ddpg-sparsity plateau --seeds 0..5
run ppo-architectures paper --cells ncap,mlp-256
run es-architectures plateau --cells ncap
run es-ablations plateau
run sparsity plateau --cells ncap-unconstrained-unshared
run es-architectures plateau --cells mlp-256 --seeds 0..5
run sparsity plateau --cells mlp-12-10-10 --seeds 0..5
run es-architectures plateau --cells mlp-64,mlp-2 --seeds 0..5
run ddpg-architectures plateau --cells mlp-64,mlp-2
run ddpg-ablations plateau
run ddpg-sparsity plateau
run es-architectures plateau
run sparsity plateau
