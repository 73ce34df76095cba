# The two commands of the quick start: `make demo` and `make test`.
CARGO ?= cargo
CORE_TARGETS := thumbv7em-none-eabihf thumbv6m-none-eabi

.PHONY: test demo deps fmt lint unit core-targets bench

deps:
	./scripts/install-deps.sh

## make test: everything CI checks, from a fresh clone.
test: deps fmt lint unit core-targets

fmt:
	$(CARGO) fmt --all -- --check

lint:
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	$(CARGO) clippy -p ncap-core --features defmt -- -D warnings

unit:
	$(CARGO) test --workspace

# ncap-core must build for the smallest targets, with and without defmt.
core-targets:
	for t in $(CORE_TARGETS); do \
		$(CARGO) build -p ncap-core --release --target $$t || exit 1; \
		$(CARGO) build -p ncap-core --release --target $$t --features defmt || exit 1; \
	done

## make demo: the main job (writes into out/).
NCAP := target/release/ncap
demo: deps
	$(CARGO) build --release -p host-sim --bin ncap
	mkdir -p out
	$(NCAP) eval --episodes 10
	$(NCAP) transfer --joints 3..13 --episodes 10 --plot out/transfer.png
	$(NCAP) trace --steps 1000 --out out/trace.csv
	$(NCAP) render --steps 333 --out out/swim.gif
	@echo
	@echo "demo outputs in out/: transfer.png (Figure 6), trace.csv (every unit, every step),"
	@echo "swim.gif (top-down body) and swim-activity.png (unit activities)"

## make bench: the benchmarks whose figures the README quotes.
bench:
	$(CARGO) bench -p ncap-core --bench step
	$(CARGO) bench -p host-sim --bench throughput
	./scripts/bench-instructions.sh
