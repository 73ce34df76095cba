#!/usr/bin/env bash
# Build or run the firmware for one board of scripts/boards.tsv.
#
#   scripts/firmware.sh BOARD cargo-command [cargo args…]   e.g. m0 build --release
#   scripts/firmware.sh --dir BOARD      the board's release directory (ELFs)
#   scripts/firmware.sh --qemu BOARD     the QEMU command line, without the ELF
#   scripts/firmware.sh --boards         every board name
#
# It passes the board's target, -C target-cpu and feature (board-<name>, for
# a board that is not its target's first), a
# target directory of its own for every board but the M4F (which keeps
# firmware-example/target/, where the other scripts and tests look), and the
# board's QEMU machine as the runner.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
table=$root/scripts/boards.tsv

row() {
    awk -F'\t' -v b="$1" '!/^#/ && $1 == b' "$table"
}
field() { row "$1" | cut -f"$2"; }
need() {
    [ -n "$(row "$1")" ] || { echo "unknown board '$1' (scripts/boards.tsv: $(boards | tr '\n' ' '))" >&2; exit 2; }
}
boards() { awk -F'\t' '!/^#/ && NF { print $1 }' "$table"; }
dir_of() {
    local t; t=$(field "$1" 2)
    if [ "$1" = m4f ]; then echo "$root/firmware-example/target/$t/release"
    else echo "$root/firmware-example/target/boards/$1/$t/release"; fi
}
qemu_of() {
    echo "qemu-system-arm -machine $(field "$1" 4) -cpu $(field "$1" 5) -nographic -monitor none -serial none -semihosting-config enable=on,target=native -kernel"
}

case "${1:-}" in
    --boards) boards; exit 0 ;;
    --dir) need "$2"; dir_of "$2"; exit 0 ;;
    --qemu) need "$2"; qemu_of "$2"; exit 0 ;;
    ""|-*) sed -n '2,8p' "$0" >&2; exit 2 ;;
esac
board=$1; shift
need "$board"
target=$(field "$board" 2)
cpu=$(field "$board" 3)
var=$(echo "$target" | tr 'a-z.-' 'A-Z__')
# (cortex-m-rt's -Tlink.x comes from firmware-example/.cargo/config.toml.)
[ "$cpu" != - ] && export "CARGO_TARGET_${var}_RUSTFLAGS=-C target-cpu=$cpu"
export "CARGO_TARGET_${var}_RUNNER=$(qemu_of "$board")"
cmd=$1; shift
extra=(--target "$target")
# build.rs picks a target's first board by itself; the others need their
# feature (so the M4F's plain `cargo build` and this script share one build).
first=$(awk -F'\t' -v t="$target" '!/^#/ && $2 == t { print $1; exit }' "$table")
[ "$first" = "$board" ] || extra+=(--features "board-$board")
[ "$board" = m4f ] || extra+=(--target-dir "$root/firmware-example/target/boards/$board")
cd "$root/firmware-example"
exec cargo "$cmd" "${extra[@]}" "$@"
