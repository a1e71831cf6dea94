# dancebench: `make test` and `make bench` set everything up on a fresh machine.
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
SEED    ?= 10000
export PYOPENGL_PLATFORM ?= egl
export NUMBA_CACHE_DIR ?= $(CURDIR)/.cache/numba
export MPLBACKEND ?= Agg

.PHONY: setup test lint bench bench-smoke bench-paper benchmarks clean

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh

lint: $(STAMP)
	$(BIN)/ruff check dancebench synth_data tests
	$(BIN)/lint-imports

test: lint
	$(BIN)/pytest -q

bench: $(STAMP)
	$(BIN)/dancebench bench --preset default --seed $(SEED) --out reports/default --force

bench-smoke: $(STAMP)
	$(BIN)/dancebench bench --preset smoke --seed $(SEED) --out reports/smoke --force

bench-paper: $(STAMP)
	$(BIN)/dancebench bench --preset paper --seed $(SEED) --out reports/paper --force

# Saved runs go to .benchmarks/ (`pytest-benchmark compare` lists and compares them).
benchmarks: $(STAMP)
	$(BIN)/pytest -q tests/benchmarks --benchmark-enable --benchmark-only --benchmark-autosave

clean:
	rm -rf $(VENV) .cache .pytest_cache
