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

## make demo: the main job (writes into out/; a few minutes on 2 cores).
demo: deps
	./scripts/demo.sh

## make bench: the benchmarks whose figures the README quotes.
bench:
	$(CARGO) bench -p ncap-core --bench step
	$(CARGO) bench -p host-sim --bench throughput
	$(CARGO) bench -p host-sim --bench es_throughput
	./scripts/bench-instructions.sh
