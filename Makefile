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

test: $(STAMP)
	$(BIN)/python -m pytest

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
