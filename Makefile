# Quick start: `make demo` (main job on the built-in simulation) and `make test`.
# Both create .venv when missing; torch==2.13.0 is installed first (a local CPU build).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= runs

.PHONY: demo experiments benchmark docs docs-check test setup lint clean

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
	$(BIN)/olfc-experiment benchmark --out $(OUT)/benchmark
	$(BIN)/olfc-experiment all --out $(OUT)/all --stamp-metrics $(OUT)/stamp_task/metrics.json \
		--benchmark-metrics $(OUT)/benchmark/metrics.json

# The OLFC benchmark (every controller against BFC over bodies and targets) and its docs page.
benchmark: setup
	$(BIN)/olfc-experiment benchmark --out $(OUT)/benchmark
	$(BIN)/olfc-experiment benchmark --design planar_arm --out $(OUT)/benchmark_planar_arm

# Every measured table of README.md and docs/ from the runs in $(OUT): the benchmark pages, and each
# `<!-- generated: KIND SOURCE -->` block whose sources exist (README's paper table from all/report.md).
docs: setup
	test ! -f $(OUT)/benchmark/metrics.json || $(BIN)/python -m olfc.experiments.benchmark_report \
		$(OUT)/benchmark/metrics.json --out docs/benchmark.md
	test ! -f $(OUT)/benchmark_unseen/metrics.json || $(BIN)/python -m olfc.experiments.benchmark_report \
		$(OUT)/benchmark_unseen/metrics.json --out docs/benchmark_unseen.md --title "Benchmark on other bodies and targets"
	$(BIN)/python -m stamp_task.report README.md docs/*.md --runs $(OUT)

# Exit 1 if a generated block differs from the runs in $(OUT) (changes nothing).
docs-check: setup
	$(BIN)/python -m stamp_task.report README.md docs/*.md --runs $(OUT) --check

test: setup
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

lint: setup
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache
