# lincam: `make demo` sets up and renders the demo; `make test` sets up and runs the tests.
.PHONY: setup demo test test-slow lint bench clean references docs example-pictures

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

# The pictures of the docs' example pages (docs/images/examples/), made by the examples themselves.
example-pictures: setup
	d=$$(mktemp -d) && cd $$d && \
	$(CURDIR)/.venv/bin/python $(CURDIR)/examples/cubist_mosaic.py --out cubist.png --width 320 --height 240 --spp 16 && \
	$(CURDIR)/.venv/bin/python $(CURDIR)/examples/pushbroom_panorama_xml.py --out pano.png --spp 16 && \
	$(CURDIR)/.venv/bin/python $(CURDIR)/examples/stereo_loader.py --out ds --pairs 1 --width 160 --height 120 && \
	cp cubist.png $(CURDIR)/docs/images/examples/cubist_mosaic.png && \
	cp pano.png $(CURDIR)/docs/images/examples/pushbroom_panorama_xml.png && \
	cp ds/pair_0000/epipolar.png $(CURDIR)/docs/images/examples/stereo_loader.png
