#!/usr/bin/env bash
# Cost of the controller on the Cortex-M4F (QEMU mps2-an386): flash and RAM
# (arm-none-eabi-size), stack high-water mark (cortex-m-rt paint-stack), and
# executed instructions per controller step at N = 5, 13 and the full
# capacity, against an MLP(64, 64) forward pass on the same MCU.
#
# QEMU models no cycles, so instructions are counted exactly by the TCG plugin
# in scripts/qemu-icount/ between the firmware's ncap_probe_start/_end markers
# (firmware-example/src/bin/icount.rs says what each window holds).
#
# Needs: gcc, qemu-system-arm, binutils-arm-none-eabi, the thumbv7em target.
set -euo pipefail
cd "$(dirname "$0")/.."
fw=firmware-example
rel=$fw/target/thumbv7em-none-eabihf/release
(cd $fw && cargo build --release --quiet)
plugin=$(mktemp -d)/libicount.so
gcc -O2 -shared -fPIC -fvisibility=hidden -o "$plugin" scripts/qemu-icount/icount.c

addr() { arm-none-eabi-nm "$rel/icount" | awk -v s="$1" '$3==s {print "0x"$1}'; }
log=$(mktemp)
qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
    -semihosting-config enable=on,target=native \
    -plugin "$plugin,start=$(addr ncap_probe_start),end=$(addr ncap_probe_end)" -d plugin \
    -kernel "$rel/icount" >"$log" 2>&1

capacity=$(grep -o 'CAPACITY: usize = [0-9]*' $fw/src/weights.rs | grep -o '[0-9]*$')
echo "== executed instructions per call (QEMU TCG plugin, exact; probe overhead subtracted)"
awk -v cap="$capacity" '
    /^window/ { w[n++] = $3 }
    function stats(label, from, count,   i, s, lo, hi, v) {
        s = 0; lo = 1e18; hi = 0
        for (i = from; i < from + count; i++) { v = w[i] - overhead; s += v; if (v < lo) lo = v; if (v > hi) hi = v }
        printf "  %-34s mean %8.1f   min %7d   max %7d   (%d calls)\n", label, s / count, lo, hi, count
    }
    END {
        overhead = w[0]
        printf "  probe overhead (empty window)      %d instructions\n", overhead
        stats("NCAP step, N = 5", 8, 120)
        stats("NCAP step, N = 13", 128, 120)
        stats("NCAP step, N = " cap " (full capacity)", 248, 120)
        stats("NCAP lean step, N = 5", 368, 120)
        stats("NCAP lean step, N = 13", 488, 120)
        stats("NCAP lean step, N = " cap " (full capacity)", 608, 120)
        stats("MLP(64, 64) forward, 23 -> 5", 728, 8)
    }' "$log"
grep "controller RAM" "$log" | sed 's/^/  /'

echo "== flash and RAM (arm-none-eabi-size; the firmware has no .data/.bss of its own)"
arm-none-eabi-size $rel/ncap-firmware $rel/server $rel/size-empty $rel/size-ncap $rel/size-mlp64 | sed 's/^/  /'
text() { arm-none-eabi-size "$rel/$1" | awk 'NR==2 {print $1}'; }
empty=$(text size-empty)
echo "  controller alone (size-ncap - size-empty): $(( $(text size-ncap) - empty )) bytes of flash"
echo "  MLP(64, 64) alone (size-mlp64 - size-empty): $(( $(text size-mlp64) - empty )) bytes of flash"
p256=$(( (23 * 256 + 256) + (256 * 256 + 256) + (256 * 5 + 5) ))
echo "  MLP(256, 256) would need $p256 f32 weights = $(( p256 * 4 )) bytes of flash for the weights alone"
echo "== stack"
qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
    -semihosting-config enable=on,target=native -kernel $rel/ncap-firmware | grep "stack" | sed 's/^/  demo firmware /'
