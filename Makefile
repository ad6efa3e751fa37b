# lincam: `make demo` sets up and renders the demo; `make test` sets up and runs the tests.
.PHONY: setup demo test test-slow lint bench clean references docs

setup:
	@bash scripts/setup.sh

demo: setup
	.venv/bin/lincam demo

test: setup
	.venv/bin/ruff check cameras renderer scenes tests benchmarks examples scripts
	.venv/bin/python -m pytest -q

test-slow: setup
	.venv/bin/python -m pytest -q -m slow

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
