#!/usr/bin/env bash
# Regenerate every experiment report and the claims tables from the results
# committed under results/experiments/ (no training): the figures, tables and
# verdicts the README and docs/experiments.md show.
#
#   scripts/experiment-reports.sh [path/to/ncap]
#
# Run it on a clean checkout: a run directory still training in a working
# tree is reported as "still running", which the committed reports (and the
# test that regenerates them) do not know about.
set -euo pipefail
cd "$(dirname "$0")/.."
ncap="${1:-target/release/ncap}"
if [ ! -x "$ncap" ]; then
    cargo build --release --workspace --bin ncap
    ncap=target/release/ncap
fi
budgets=()
for file in experiments/*.json; do
    name="$(basename "$file" .json)"
    for dir in results/experiments/"$name"/*/; do
        [ -d "$dir" ] || continue
        budget="$(basename "$dir")"
        "$ncap" experiment report "$file" --budget "$budget"
        budgets+=("$budget")
    done
done
for budget in $(printf '%s\n' "${budgets[@]}" | sort -u); do
    "$ncap" experiment claims --budget "$budget"
done
