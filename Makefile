# Two commands: `make repro` (set-up + dvc repro on the default profile) and
# `make test` (set-up + every test, including the toy-pipeline hash check).
PROFILE ?= default
TORCH ?= auto
VENV := .venv
BIN := $(VENV)/bin
export PATH := $(CURDIR)/$(BIN):$(PATH)

.PHONY: setup repro test test-fast bench doctor lint profile golden lock

# TORCH=cpu|cuda|auto: torch's build (auto: cuda when an NVIDIA GPU is present; scripts/setup.sh)
setup:
	@TORCH=$(TORCH) bash scripts/setup.sh

profile: setup
	@$(BIN)/python -m hypertasr profile $(PROFILE)

repro: profile
	$(BIN)/dvc repro

doctor: setup
	@$(BIN)/python -m hypertasr doctor

# The toy-pipeline hash check runs beside the rest of the suite, on the other core (scripts/test.sh)
test: setup
	$(BIN)/lint-imports --no-cache
	@PYTHON=$(BIN)/python bash scripts/test.sh

test-fast: setup
	$(BIN)/python -m pytest -q -p no:cacheprovider -m "not sim and not e2e" tests

bench: setup
	$(BIN)/python -m hypertasr.bench all

lint: setup
	$(BIN)/ruff check src stages tests scripts
	$(BIN)/lint-imports --no-cache

golden: setup
	UPDATE_GOLDEN=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/e2e -s

lock:
	@bash scripts/lock.sh
