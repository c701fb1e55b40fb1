# Two set-up commands: `make demo` and `make test`. Both create .venv/ and install lfg into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export UV_CACHE_DIR := $(CURDIR)/.venv/.uv-cache

.PHONY: demo test lint format bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip uv
	$(BIN)/uv pip install -q --python $(BIN)/python -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/lfg reproduce --quick --out out/demo

# Two pytest workers: the machines are 2-core, and a test waiting on a compile or a
# subprocess leaves a core idle (13.3 min serial, 9.8 min with two workers, measured;
# 21.4 min with two workers on a machine twice as slow; 15 min at XLA optimisation
# level 0, which tests/conftest.py sets, docs/testing.md).
# --durations: the slowest tests, in every CI log, for whoever trims the suite next.
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 --durations=15

lint: $(STAMP)
	$(BIN)/ruff check lfg tests
	$(BIN)/ruff format --check lfg tests

format: $(STAMP)
	$(BIN)/ruff check --fix lfg tests
	$(BIN)/ruff format lfg tests

bench: $(STAMP)
	$(BIN)/lfg bench sim

clean:
	rm -rf $(VENV) out
