#!/usr/bin/env bash
# Fuzz every parser of untrusted input (fuzz/fuzz_targets/): weights files,
# trainer configs and experiment files, checkpoints, baking, and the
# firmware's line protocol built for the host.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET ...]
#
# `make test` runs a short smoke (10 s per target); run longer by hand, e.g.
# `scripts/fuzz.sh 3600 weights_file`. cargo-fuzz needs the nightly
# toolchain: without one this says so and skips (exit 0). A crash leaves its
# input in fuzz/artifacts/<target>/; turn it into a regression test by
# copying it to fuzz/regressions/<target>/ (replayed on every run).
set -euo pipefail
cd "$(dirname "$0")/.."
# cargo-fuzz runs the targets itself, not through cargo, so the workspace's
# .cargo/config.toml does not reach them: the trainers (the run_files
# target trains and resumes DDPG) need candle on one thread.
export RAYON_NUM_THREADS=1 CANDLE_NUM_THREADS=1
secs="${1:-10}"
shift || true

if ! rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
    echo "fuzz: no nightly toolchain (cargo fuzz needs one); skipping"
    exit 0
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list)
fi
cargo +nightly fuzz build
# The targets write scratch runs under the temporary directory, and
# libFuzzer ends its process without running destructors: give them one of
# their own and remove it however the script ends.
scratch="$(mktemp -d -t ncap-fuzz.XXXXXX)"
trap 'rm -rf "$scratch"' EXIT
export TMPDIR="$scratch"
for t in "${targets[@]}"; do
    corpus="fuzz/corpus/$t"
    mkdir -p "$corpus"
    # Every regression input must pass before the search starts.
    if [ -d "fuzz/regressions/$t" ]; then
        cargo +nightly fuzz run "$t" fuzz/regressions/$t/* -- -runs=1
    fi
    # -rss_limit_mb / -malloc_limit_mb: an input that makes us allocate
    # without bound is a crash, not a slow run.
    cargo +nightly fuzz run "$t" "$corpus" "fuzz/seeds/$t" -- \
        -max_total_time="$secs" -rss_limit_mb=2048 -malloc_limit_mb=1024 \
        -max_len=65536 -timeout=10 -print_final_stats=1
done
