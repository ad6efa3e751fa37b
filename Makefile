# lincam: `make demo` sets up and renders the demo; `make test` sets up and runs the tests.
.PHONY: setup demo test test-slow lint bench clean references docs

setup:
	@bash scripts/setup.sh

demo: setup
	.venv/bin/lincam demo

# The suite runs in a random order (pytest-randomly: `PYTEST_ARGS=-p no:randomly` keeps the file order,
# `PYTEST_ARGS=--randomly-seed=N` repeats an order) on every core (pytest-xdist: `PYTEST_WORKERS=0` for one process).
PYTEST_WORKERS ?= auto
PYTEST_ARGS ?=

test: setup
	.venv/bin/ruff check lincam cameras renderer scenes tests benchmarks examples scripts
	.venv/bin/python -m pytest -q -n $(PYTEST_WORKERS) $(PYTEST_ARGS)

test-slow: setup
	.venv/bin/python -m pytest -q -n $(PYTEST_WORKERS) -m slow $(PYTEST_ARGS)

bench: setup
	.venv/bin/python benchmarks/bench_projection.py

docs: setup
	.venv/bin/python -m pip install -q -e '.[docs]'
	.venv/bin/python -m sphinx -b html -W --keep-going -q docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

clean:
	rm -rf outputs/demo .pytest_cache docs/_build

references: setup
	.venv/bin/lincam regress tests/references/suite.toml --update
