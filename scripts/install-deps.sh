#!/usr/bin/env bash
# Install what `make test` / `make demo` need on a fresh Debian 12 machine,
# skipping whatever is already present (so repeated runs cost nothing).
set -euo pipefail

# gcc builds the QEMU instruction-counting plugin (scripts/mcu-cost.sh);
# Open MPI and libclang (rsmpi's bindgen) the `mpi` feature of host-sim.
APT_PACKAGES=(libmujoco-dev qemu-system-arm binutils-arm-none-eabi fonts-dejavu-core gcc
    libopenmpi-dev openmpi-bin libclang-dev)
# Every Cortex-M class of scripts/boards.tsv: M0, M3, M4F/M7, M33/M55.
RUST_TARGETS=(thumbv7em-none-eabihf thumbv6m-none-eabi thumbv7m-none-eabi thumbv8m.main-none-eabihf)

# The Python package (make python) is built into a virtual environment.
python3 -m venv --help >/dev/null 2>&1 || APT_PACKAGES+=(python3-venv python3-pip)

missing=()
for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    echo "install-deps: apt-get install ${missing[*]}"
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

installed_targets=$(rustup target list --installed)
for t in "${RUST_TARGETS[@]}"; do
    grep -qx "$t" <<<"$installed_targets" || rustup target add "$t"
done
for c in clippy rustfmt; do
    rustup component list --installed | grep -q "^$c" || rustup component add "$c"
done
