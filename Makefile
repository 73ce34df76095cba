# The two commands of the quick start: `make demo` and `make test`.
CARGO ?= cargo
CORE_TARGETS := thumbv7em-none-eabihf thumbv6m-none-eabi thumbv7m-none-eabi thumbv8m.main-none-eabihf

.PHONY: test demo deps fmt lint unit core-targets firmware hil mcu-cost bench fuzz mpi python python-bench

deps:
	./scripts/install-deps.sh

## make test: everything CI checks, from a fresh clone.
test: deps fmt lint firmware unit core-targets hil mcu-cost python mpi fuzz

fmt:
	$(CARGO) fmt --all -- --check
	cd firmware-example && $(CARGO) fmt -- --check
	cd fuzz && $(CARGO) fmt -- --check

lint:
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	$(CARGO) clippy -p ncap-core --features defmt -- -D warnings
	$(CARGO) clippy -p ncap-core --features serde -- -D warnings
	# Docs on public items are part of the product: no broken links.
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --workspace --no-deps

# In the release profile, whose build `hil` and `python` reuse: a second,
# dev-profile build of every dependency (candle, plotters) cost minutes of
# the 2-core budget and tested the same optimised code (dev is opt-level 2).
unit:
	$(CARGO) test --workspace --release

# ncap-core must build for the smallest targets, with and without defmt.
core-targets:
	for t in $(CORE_TARGETS); do \
		$(CARGO) build -p ncap-core --release --target $$t || exit 1; \
		$(CARGO) build -p ncap-core --release --target $$t --features defmt || exit 1; \
		$(CARGO) build -p ncap-core --release --target $$t --features serde || exit 1; \
	done

# The firmware (thumbv7em, panic-never release build), its defmt variant
# (run once: it must write defmt frames), the small-part layout, and lints. Built from inside the folder so its .cargo/config.toml applies.
# Then the demo firmware on every board of scripts/boards.tsv (M0 to M55),
# each on its QEMU machine; it exits non-zero if a check fails.
firmware:
	cd firmware-example && $(CARGO) run --release --features defmt --bin ncap-firmware
	test -s firmware-example/ncap-defmt.bin && rm firmware-example/ncap-defmt.bin
	cd firmware-example && $(CARGO) build --release --no-default-features --features panic-never,small-mcu
	cd firmware-example && $(CARGO) clippy --release -- -D warnings
	cd firmware-example && $(CARGO) clippy --release --features defmt -- -D warnings
	cd firmware-example && $(CARGO) build --release
	cd firmware-example && $(CARGO) run --release --bin ncap-firmware
	for b in $$(scripts/firmware.sh --boards); do \
		scripts/firmware.sh $$b run --release --quiet --bin ncap-firmware || exit 1; \
	done

# Firmware in the loop: MuJoCo here, every action from the firmware in QEMU,
# for the ES-trained controller on every board, the PPO-trained one, and
# the navigator steering to its target (the `G` step, baked steering law).
# `ncap` is built over the whole workspace, as `unit` builds it: with
# `-p host-sim` the features unify differently (syn without pyo3's
# `visit-mut`, ncap-core without its empty `default`), which changes no
# code but every crate's hash, and cargo rebuilt candle and everything
# above it (6.3 min of a fresh clone's `make test`) for the same binary.
hil: firmware
	$(CARGO) build --release --workspace --bin ncap
	for b in $$(scripts/firmware.sh --boards); do \
		scripts/firmware.sh $$b build --release --quiet --bin server || exit 1; \
		target/release/ncap hil --seed 0 --board $$b || exit 1; \
	done
	target/release/ncap hil --seed 0 --firmware firmware-example/target/thumbv7em-none-eabihf/release/server_ppo --weights results/runs/ppo-ncap-n5/weights.json
	target/release/ncap hil --seed 0 --firmware firmware-example/target/thumbv7em-none-eabihf/release/server_tonic --weights results/runs/tonic-import/weights.json
	target/release/ncap hil --task navigate --seed 0 --firmware firmware-example/target/thumbv7em-none-eabihf/release/server_nav --weights results/experiments/navigate-swimmer6/quick/ncap/seed-0/weights.json

## make python: `import ncap` (host-sim/python), built by maturin as a wheel
## and installed into a virtual environment of its own, then its tests:
## Gymnasium's checker, episodes equal to `ncap eval`'s to the bit, the vector
## environment equal to the single one, the firmware's return (after `hil`,
## which builds the firmware), `ncap bake`'s bytes and hostile inputs.
PY_VENV := target/python-venv
python:
	test -x $(PY_VENV)/bin/python || python3 -m venv $(PY_VENV)
	$(PY_VENV)/bin/pip install -q --disable-pip-version-check "maturin>=1.5,<2" "gymnasium>=1.0,<2" "numpy>=1.24" "pytest>=7"
	$(PY_VENV)/bin/maturin build --release --quiet --compatibility linux --auditwheel skip -m host-sim/python/Cargo.toml -o target/wheels
	$(PY_VENV)/bin/pip install -q --disable-pip-version-check --no-deps --force-reinstall target/wheels/ncap-*-abi3-*.whl
	$(CARGO) build --release --workspace --bin ncap
	# From the top, and with -P, so `import ncap` is the installed wheel, not
	# the source folder (which has no built extension).
	$(PY_VENV)/bin/python -P -m pytest -q -p no:cacheprovider host-sim/python/tests

## make python-bench: the Python environments' steps/s beside dm_control's
## and the bare physics, as ratios (dm_control is installed into the venv).
python-bench: python
	$(PY_VENV)/bin/pip install -q --disable-pip-version-check dm_control
	$(PY_VENV)/bin/python host-sim/python/bench/env_rate.py

## make mpi: host-sim with the `mpi` feature (Open MPI): lints, and ES on
## 1, 2 and 3 ranks giving one process's weights to the bit, resume across
## a change of K, a rank killed mid-run (host-sim/tests/mpi.rs).
## Over the whole workspace, so features unify as in `lint` and `unit`.
## It reuses `unit`'s candle: only the mpi crates and ncap-train and what is
## above it are rebuilt (2m10s for the test build in a fresh clone's log).
mpi:
	$(CARGO) clippy --workspace --all-targets --features host-sim/mpi -- -D warnings
	$(CARGO) test --release --workspace --features host-sim/mpi --test mpi

## make fuzz: every fuzz target for 10 s (skipped, saying so, without a
## nightly toolchain); longer: scripts/fuzz.sh 3600 [TARGET].
fuzz:
	./scripts/fuzz.sh 10

## make mcu-cost: instructions per step, flash, RAM and stack on every
## Cortex-M board (the matrix), and the M4F against an MLP(64, 64).
mcu-cost: firmware
	./scripts/mcu-cost.sh

## make demo: the main job (writes into out/; a few minutes on 2 cores).
demo: deps
	./scripts/demo.sh

## make bench: the benchmarks whose figures the README quotes.
bench:
	$(CARGO) bench -p ncap-core --bench step
	$(CARGO) bench -p host-sim --bench throughput
	$(CARGO) bench -p host-sim --bench es_throughput
	$(CARGO) bench -p host-sim --bench rl_throughput
	./scripts/bench-instructions.sh
	$(CARGO) build --release -p host-sim --features mpi
	./scripts/bench-mpi.sh
	python3 scripts/mpi-model.py
