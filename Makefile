# softgrasp: `make demo` runs the main job on a built-in example, `make test` runs the test suite,
# `make lint` and `make typecheck` the static checks CI runs first.
# Each creates the virtual environment they need (.venv) from pyproject.toml with pip alone.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export OMP_NUM_THREADS ?= 1

.PHONY: demo test lint typecheck bench clean env

env: $(STAMP)

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) on PATH"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev,scan,ray]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/softgrasp demo

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks scripts examples

# mypy on src/ with the settings in pyproject.toml ([tool.mypy]).
typecheck: $(STAMP)
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python benchmarks/metrics.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache build src/*.egg-info
