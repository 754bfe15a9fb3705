# Common tasks. `make help` lists them. Every target runs inside the project's virtual
# environment (.venv), which `make venv` creates.
.DEFAULT_GOAL := help
VENV ?= .venv
ACT := . $(VENV)/bin/activate &&
# Faster local builds of the extension (no fat LTO); `make build-release` uses the real profile.
FAST := CARGO_PROFILE_RELEASE_LTO=off CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16

.PHONY: help venv build build-release test test-rust test-python lint fmt typecheck bench docs reproduce fuzz firmware clean

help: ## List the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-14s %s\n", $$1, $$2}'

venv: ## Create .venv and install the package with every extra (as the README does)
	python3 -m venv $(VENV)
	$(ACT) python -m pip install --upgrade pip && python -m pip install -e ".[dev]" maturin

build: ## Rebuild the extension in place, quickly (release, no LTO)
	$(ACT) $(FAST) maturin develop --release

build-release: ## Rebuild the extension with the shipping profile (for benchmarks)
	$(ACT) maturin develop --release

test: test-rust test-python ## Every test, Rust and Python

test-rust: ## Rust tests (std and no_std builds of the core)
	cargo test --workspace --exclude fxtc-py
	cargo test -p fxtc-core --no-default-features

test-python: ## Python tests
	$(ACT) python -m pytest

lint: ## Formatting, clippy, rustdoc, ruff and mypy checks (what CI runs)
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc -p fxtc-core --no-deps
	$(ACT) ruff check python tests benches examples && ruff format --check python tests benches examples
	$(ACT) mypy --strict python/fxtc

fmt: ## Format Rust and Python sources
	cargo fmt --all
	$(ACT) ruff format python tests benches examples && ruff check --fix python tests benches examples

typecheck: ## mypy --strict over the package
	$(ACT) mypy --strict python/fxtc

bench: build-release ## Benchmarks on the shipping build (Rust step, Python latency, paced loop, ensemble)
	cargo bench -p fxtc-core --bench step
	$(ACT) python benches/python_latency.py
	$(ACT) python benches/paced_loop.py
	$(ACT) python benches/ensemble.py

docs: ## Rust API docs (target/doc/fxtc_core/index.html)
	RUSTDOCFLAGS="-D warnings" cargo doc -p fxtc-core --no-deps

reproduce: ## Re-run the paper's study into results/
	$(ACT) fxtc reproduce --out results

fuzz: ## Fuzz the core for 10^6 executions (nightly toolchain, cargo-fuzz)
	bash fuzz/run.sh

firmware: ## Build the Cortex-M4F firmware example, run it under QEMU, check it (f32 and f64)
	bash scripts/firmware.sh

clean: ## Remove build outputs
	cargo clean
	rm -rf crates/fxtc-fw/target
	rm -rf results dist build .pytest_cache .mypy_cache .ruff_cache
