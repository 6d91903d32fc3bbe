# synstand: every target does its own set-up from a fresh clone.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.synstand-installed

.PHONY: setup demo reproduce test test-fast test-rust test-python lint bench bench-rss bench-calibrate seeds nominal clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# Cargo profile of the development build (setup, test, lint): see Cargo.toml. The wheel
# (`pip install .`) and `make bench` use the release profile (fat LTO).
DEV_PROFILE := ci

# Install the Python dependencies (pyproject.toml) and build the Rust extension (pip builds it
# through maturin, the PEP 517 backend, here in the quick-to-compile profile).
$(STAMP): $(BIN)/python pyproject.toml Cargo.toml Cargo.lock $(shell find crates -type f -not -path '*/target/*' 2>/dev/null)
	MATURIN_PEP517_ARGS="--profile $(DEV_PROFILE)" $(BIN)/pip install --quiet -e ".[dev,bench,all]"
	touch $(STAMP)

setup: $(STAMP)

## The main job: the paper's Fig. 8 experiment (δ3 ∈ {−100, −50, 0, 50, 100} ms) with the
## default model's nominal synergies: its table once, out/fig8_*.parquet, out/paper_fig8.rrd.
demo: setup
	$(BIN)/synstand fig8 sweeps/paper_fig8.toml --out out

## The whole study: reference subject → C3D → extraction → Fig. 8 with the extracted synergies →
## figures, claims table and recordings in out/reproduce/report.md (several minutes).
reproduce: setup
	$(BIN)/synstand reproduce --out out/reproduce
	$(BIN)/synstand fig8 sweeps/paper_fig8.toml --synergies out/reproduce/synergies.toml --out out/extracted --no-rrd

## Every test: the quality gates (`make lint`), Rust (cargo test) and Python (pytest, all tests).
test: setup lint test-rust test-python

## The same without the tests marked `slow` (ten seconds or more each, with their fixtures).
test-fast: setup lint test-rust
	$(BIN)/python -m pytest -q -m "not slow"

test-rust:
	cargo test --workspace --exclude synstand-py --profile $(DEV_PROFILE)

test-python: setup
	$(BIN)/python -m pytest -q

## Quality gates: ruff (lint incl. docstrings, format), mypy, stubtest of the extension's stubs,
## the package's import layers, rustfmt and clippy.
lint: setup
	command -v rustup >/dev/null && rustup component add rustfmt clippy >/dev/null 2>&1 || true
	$(BIN)/ruff check python tests tools benchmarks
	$(BIN)/ruff format --check python tests tools benchmarks
	$(BIN)/mypy
	$(BIN)/python -m mypy.stubtest synstand._core
	$(BIN)/python tools/check_layers.py
	cargo fmt --all -- --check
	PYO3_PYTHON=$(abspath $(BIN)/python) cargo clippy --workspace --all-targets --profile $(DEV_PROFILE) -- -D warnings

## Benchmarks (numbers in docs/performance.md): criterion, simulate vs MuJoCo, sweeps, extraction.
## `make bench-rss` adds the 100,000-point peak-RSS sweep (several minutes).
bench: setup
	$(BIN)/maturin develop --release --quiet  # the extension with fat LTO, as the wheel has it
	cargo bench -p synstand-core --bench engine
	$(BIN)/python benchmarks/bench_simulate.py
	$(BIN)/python benchmarks/bench_sweep.py --rss-points 0
	$(BIN)/python benchmarks/bench_extract.py

bench-rss: setup
	$(BIN)/maturin develop --release --quiet
	$(BIN)/python benchmarks/bench_sweep.py

## The calibration rule's time on the default (issue 8's goal ≤ 10 min on 2 cores; three searches since engine 0.10, two stages of them since 0.11: docs/results.md).
bench-calibrate: setup
	$(BIN)/python benchmarks/bench_calibrate.py

## Issue 8's subject-seed check: the reference subject at seeds 1–5, each extracted and calibrated
## by the rule, and the paper's pattern of each (two stages of three searches each: ≈ 20–30 min per seed on 2 cores on engine 0.11, ≈ 1–1.5 h since engine 0.14, whose step 10 takes 64–76 min; resumable).
seeds: setup
	$(BIN)/python -m tools.calibration.seeds --out out/seeds

## Regenerate the reference motion and nominal synergies (models/), reproducibly. The tools live in
## tools/calibration (not in the wheel) and run from the repository root.
nominal: setup
	$(BIN)/python -m tools.calibration.nominal --out models

clean:
	rm -rf $(VENV) target out
