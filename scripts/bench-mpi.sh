#!/usr/bin/env bash
# ES over MPI against one process, in the same run: env steps/s and seconds
# per generation for K = 1, 2 and 4 ranks (4 oversubscribes 2 cores, to show
# contention), and the time spent waiting for the slowest rank and in the
# exchange itself. The paper's episode (1000 steps) and evaluation (10
# episodes), population 64, a few generations, one thread per rank.
# Then scripts/mpi-model.py turns the measured costs into the scaling model.
#
#   scripts/bench-mpi.sh [generations]     (needs ncap built with --features mpi)
set -euo pipefail
cd "$(dirname "$0")/.."
gens=${1:-4}
ncap=target/release/ncap
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
args=(train es --policy ncap --population 64 --generations "$gens" --episode-steps 1000 --eval-episodes 10 --threads 1)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
t0=$(date +%s.%N)
"$ncap" "${args[@]}" --quiet --out "$tmp/local" >/dev/null
t1=$(date +%s.%N)
local_gen=$(echo "($t1 - $t0) / $gens" | bc -l)
printf 'one process, 1 thread (baseline): %.4f s per generation\n' "$local_gen"
for k in 1 2 4; do
    line=$(mpirun --oversubscribe -np "$k" "$ncap" "${args[@]}" --mpi --out "$tmp/k$k" 2>/dev/null | grep '^MPI:')
    echo "$line"
    python3 -c "import json,sys; a=json.load(open('$tmp/local/checkpoint.json'))['theta']; b=json.load(open('$tmp/k$k/checkpoint.json'))['theta']; sys.exit(0 if a==b else 1)" \
        || { echo "K = $k: weights differ from one process" >&2; exit 1; }
    per_gen=$(sed -E 's/.* ([0-9.]+) s per generation.*/\1/' <<<"$line")
    printf '  K = %d: speed-up over one process %.2fx (same weights to the bit)\n' "$k" "$(echo "$local_gen / $per_gen" | bc -l)"
done
