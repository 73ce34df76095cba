#!/usr/bin/env bash
# Cost of the controller on every Cortex-M board of scripts/boards.tsv (or
# the boards named as arguments): executed instructions per controller step
# at N = 5, 13 and the full capacity (the recording step and the lean one),
# flash of the controller alone, its state RAM and the stack high-water mark;
# then the M4F in detail, against an MLP(64, 64) forward pass.
#
# QEMU models no cycles, so instructions are counted exactly by the TCG plugin
# in scripts/qemu-icount/ between the firmware's ncap_probe_start/_end markers
# (firmware-example/src/bin/icount.rs says what each window holds). Soft-float
# boards (M0, M3) count the library calls' instructions too.
#
# The last table turns instructions into the slowest clock that keeps up
# with the control rate (33.3 Hz, a 30 ms step): at a deliberately
# pessimistic 3 cycles per instruction, the ratio of each board's clock to
# that is the margin.
#
# Needs: gcc, qemu-system-arm, binutils-arm-none-eabi, the boards' targets.
set -euo pipefail
cd "$(dirname "$0")/.."
boards=("$@")
[ ${#boards[@]} -gt 0 ] || mapfile -t boards < <(scripts/firmware.sh --boards)
bins=(icount size-empty size-ncap size-lean size-mlp64 ncap-firmware server)
plugin=$(mktemp -d)/libicount.so
gcc -O2 -shared -fPIC -fvisibility=hidden -o "$plugin" scripts/qemu-icount/icount.c
capacity=$(grep -o 'CAPACITY: usize = [0-9]*' firmware-example/src/weights.rs | grep -o '[0-9]*$')
field() { awk -F'\t' -v b="$1" '!/^#/ && $1 == b' scripts/boards.tsv | cut -f"$2"; }

# One board: build, count, and print "name key=value …" for the tables.
measure() {
    local b=$1 rel log
    local args=()
    for x in "${bins[@]}"; do args+=(--bin "$x"); done
    scripts/firmware.sh "$b" build --release --quiet "${args[@]}"
    rel=$(scripts/firmware.sh --dir "$b")
    addr() { arm-none-eabi-nm "$rel/icount" | awk -v s="$1" '$3==s {print "0x"$1}'; }
    log=$(mktemp)
    # shellcheck disable=SC2046 # the QEMU command line is meant to split
    $(scripts/firmware.sh --qemu "$b" | sed 's/ -kernel$//') \
        -plugin "$plugin,start=$(addr ncap_probe_start),end=$(addr ncap_probe_end)" -d plugin \
        -kernel "$rel/icount" >"$log" 2>&1
    text() { arm-none-eabi-size "$rel/$1" | awk 'NR==2 {print $1}'; }
    local empty; empty=$(text size-empty)
    awk -v b="$b" -v cap="$capacity" \
        -v flash=$(( $(text size-ncap) - empty )) -v flash_lean=$(( $(text size-lean) - empty )) \
        -v flash_mlp=$(( $(text size-mlp64) - empty )) -v server=$(text server) '
        /^window/ { w[n++] = $3 }
        /controller RAM/ { ram = $3; stack = $8 }
        function mean(from, count,   i, s) {
            s = 0; for (i = from; i < from + count; i++) s += w[i] - w[0]; return s / count
        }
        function max(from, count,   i, m) {
            m = 0; for (i = from; i < from + count; i++) if (w[i] - w[0] > m) m = w[i] - w[0]; return m
        }
        END {
            printf "%s full5=%.0f full13=%.0f fullcap=%.0f lean5=%.0f lean5max=%d lean13=%.0f leancap=%.0f mlp=%.0f", \
                b, mean(8, 120), mean(128, 120), mean(248, 120), mean(368, 120), max(368, 120), \
                mean(488, 120), mean(608, 120), mean(728, 8)
            printf " flash=%d flash_lean=%d flash_mlp=%d server=%d ram=%d stack=%d overhead=%d\n", \
                flash, flash_lean, flash_mlp, server, ram, stack, w[0]
        }' "$log"
    rm -f "$log"
}

rows=$(mktemp)
for b in "${boards[@]}"; do measure "$b" >>"$rows"; done
get() { grep "^$1 " "$rows" | tr ' ' '\n' | awk -F= -v k="$2" '$1 == k {print $2}'; }

echo "== the matrix: instructions per step (QEMU TCG plugin, exact; probe overhead subtracted; mean of 120 steps)"
printf '| board | QEMU machine | FPU | step N=5 | N=13 | N=%s | lean step N=5 (max) | N=13 | N=%s | flash, controller alone (lean) | state RAM | stack high-water mark |\n' "$capacity" "$capacity"
echo '|---|---|---|---|---|---|---|---|---|---|---|---|'
for b in "${boards[@]}"; do
    printf '| %s | %s | %s | %s | %s | %s | **%s** (%s) | %s | %s | %s B (%s B) | %s B | %s B |\n' \
        "$b" "$(field "$b" 4)" "$(field "$b" 6)" "$(get "$b" full5)" "$(get "$b" full13)" "$(get "$b" fullcap)" \
        "$(get "$b" lean5)" "$(get "$b" lean5max)" "$(get "$b" lean13)" "$(get "$b" leancap)" \
        "$(get "$b" flash)" "$(get "$b" flash_lean)" "$(get "$b" ram)" "$(get "$b" stack)"
done

echo
echo "== keeping up with 33.3 Hz at 3 cycles per instruction (lean step; the modelled board's clock)"
echo '| board | part | clock | lean step N=5 | slowest clock that keeps up | margin at N=5 | margin at N=16 |'
echo '|---|---|---|---|---|---|---|'
for b in "${boards[@]}"; do
    awk -v b="$b" -v part="$(field "$b" 8)" -v mhz="$(field "$b" 7)" \
        -v i5="$(get "$b" lean5)" -v icap="$(get "$b" leancap)" 'BEGIN {
        need = i5 * 3 * (1000 / 30)               # cycles per second at N = 5
        printf "| %s | %s | %s MHz | %d | %.3f MHz | %.0fx | %.0fx |\n", \
            b, part, mhz, i5, need / 1e6, mhz * 1e6 / need, mhz * 1e6 / (icap * 3 * (1000 / 30))
    }'
done

if grep -q "^m4f " "$rows"; then
    echo
    echo "== the M4F in detail, against an MLP(64, 64) on the same MCU"
    echo "  NCAP step (recording activities), N = 5:  $(get m4f full5) instructions"
    echo "  NCAP lean step, N = 5:                     $(get m4f lean5) (max $(get m4f lean5max))"
    echo "  MLP(64, 64) forward, 23 -> 5, tanh:        $(get m4f mlp)"
    echo "  flash: controller alone $(get m4f flash) B (lean $(get m4f flash_lean) B), MLP(64, 64) alone $(get m4f flash_mlp) B, whole server $(get m4f server) B"
    p256=$(( (23 * 256 + 256) + (256 * 256 + 256) + (256 * 5 + 5) ))
    echo "  MLP(256, 256) would need $p256 f32 weights = $(( p256 * 4 )) bytes of flash for the weights alone"
    rel=$(scripts/firmware.sh --dir m4f)
    qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
        -semihosting-config enable=on,target=native -kernel "$rel/ncap-firmware" | grep "stack" | sed 's/^/  demo firmware /'
fi
rm -f "$rows"
