# Everything runs inside .venv, made from the project's own files.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup demo test test-browser lint docs bench bench-read bench-long bench-batch bench-segmentation bench-phases clean

$(BIN)/impercept: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	@touch $@

setup: $(BIN)/impercept

demo: setup
	$(BIN)/impercept analyze sample_logs/weighing-machine.csv -o results

test: setup
	$(BIN)/python -m pytest -q

# the overview page (index.html) in headless Chromium (Debian: apt-get install -y chromium)
test-browser: setup
	$(BIN)/python tests/browser/check_overview.py

lint: setup
	$(BIN)/ruff check impercept tests bench
	$(BIN)/mypy

# README.md and docs/*.md from docs/templates/, with every number from a fresh run of the sample logs
docs: setup
	$(BIN)/python docs/generate.py

bench: setup
	$(BIN)/python -m bench.bench_estimator

bench-read: setup
	$(BIN)/python -m bench.bench_read

bench-long: setup
	$(BIN)/python -m bench.bench_long

bench-batch: setup
	$(BIN)/python -m bench.bench_batch

bench-segmentation: setup
	$(BIN)/pip install -q -e '.[test,bench]'
	$(BIN)/python -m bench.bench_segmentation

bench-phases: setup
	$(BIN)/python -m bench.bench_phases

clean:
	rm -rf $(VENV) results .pytest_cache .mypy_cache .ruff_cache
