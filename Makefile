# Quick start: `make demo` (main job on the built-in simulation) and `make test`.
# Both create .venv when missing; torch==2.13.0 is installed first (a local CPU build).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= runs

.PHONY: demo experiments test setup lint clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

demo: setup
	$(BIN)/stamp-task --out $(OUT)/stamp_task

experiments: setup
	$(BIN)/stamp-task --out $(OUT)/stamp_task
	$(BIN)/olfc-experiment all --out $(OUT)/all --stamp-metrics $(OUT)/stamp_task/metrics.json

test: setup
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

lint: setup
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache
