#!/usr/bin/env bash
# Instruction counts of the closed loop against the bare mj_step loop, under
# callgrind: repeatable to the instruction whatever else the machine does,
# unlike wall-clock rates on a shared 2-vCPU VM.
#
#   scripts/bench-instructions.sh [--joints N] [--episodes K]
#
# Counts only inside the measured function (bare or ncap), so model loading
# and the replay recording are excluded. Needs valgrind (apt-get install valgrind).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "needs valgrind: apt-get install valgrind" >&2; exit 1; }
bin=$(cargo bench -p host-sim --bench throughput --no-run --message-format=json 2>/dev/null \
    | grep -o '"executable":"[^"]*throughput[^"]*"' | tail -1 | cut -d'"' -f4)
[ -x "$bin" ] || { echo "could not build the throughput bench" >&2; exit 1; }
args=("--episodes" "2" "$@")
declare -A ir
for mode in bare ncap; do
    out=$(mktemp)
    valgrind --tool=callgrind --callgrind-out-file=/dev/null --collect-atstart=no \
        --toggle-collect="throughput::$mode" "$bin" --only "$mode" "${args[@]}" 2>"$out" >/dev/null
    ir[$mode]=$(grep -o 'Collected : [0-9]*' "$out" | grep -o '[0-9]*$')
    rm -f "$out"
done
echo "instructions, ${args[*]}:"
echo "  bare mj_step loop: ${ir[bare]}"
echo "  ncap closed loop:  ${ir[ncap]}"
awk -v b="${ir[bare]}" -v n="${ir[ncap]}" 'BEGIN { printf "  ncap throughput / bare = %.4f (bare instructions / ncap instructions)\n", b / n }'
