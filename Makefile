# Everything the project needs is installed by these targets into .venv.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba-cache
# The shortest capture of the 1404 rig (44 s), replayed by wheel-check.
WHEEL_CHECK_CAPTURE := data/am32/VIMDRONES_L431/sitl_square_v2.jsonl.gz

.PHONY: run test lint bench bench-env docs docs-check dist wheel-check clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@ $(VENV)/.installed

run: $(VENV)/.installed
	$(BIN)/bldcsim run paper

test: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks examples
	BLDCSIM_INLINE=never $(BIN)/python -m pytest -q -n auto --dist loadfile

bench: $(VENV)/.installed-test
	$(BIN)/python benchmarks/bench_engine.py

$(VENV)/.installed-bench: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	touch $@ $(VENV)/.installed-test $(VENV)/.installed

bench-env: $(VENV)/.installed-bench
	$(BIN)/python benchmarks/bench_env.py

$(VENV)/.installed-docs: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[docs,test]"
	touch $@ $(VENV)/.installed-test $(VENV)/.installed

# The site in site/.
docs: $(VENV)/.installed-docs
	$(BIN)/mkdocs build --strict --site-dir site

docs-check: docs
	$(BIN)/python docs/check_site.py

$(VENV)/.installed-dist: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dist]"
	touch $@ $(VENV)/.installed

# Wheel and sdist in dist/.
dist: $(VENV)/.installed-dist
	rm -rf dist
	$(BIN)/python -m build --outdir dist .
	$(BIN)/twine check --strict dist/*

# The wheel installed without extras into a fresh venv, run from outside the source tree with
# an empty numba cache: --version, the paper scenario, a replay, and the one-line refusals of
# the features whose extras are not installed.
wheel-check: dist
	@set -eu; \
	tmp=$$(mktemp -d); trap 'rm -rf "$$tmp"' EXIT; \
	wheel=$$(ls $(CURDIR)/dist/bldcsim-*.whl); \
	capture=$(CURDIR)/$(WHEEL_CHECK_CAPTURE); \
	echo "wheel-check: $$(basename $$wheel) into a fresh venv in $$tmp"; \
	$(PYTHON) -m venv "$$tmp/venv"; \
	"$$tmp/venv/bin/python" -m pip install --quiet "$$wheel"; \
	cd "$$tmp"; \
	export NUMBA_CACHE_DIR="$$tmp/numba-cache"; \
	"$$tmp/venv/bin/python" -c "import importlib.util as u, sys; \
	found = [m for m in ('dask', 'distributed', 'gymnasium') if u.find_spec(m)]; \
	sys.exit(f'wheel-check: a plain install brought {found}' if found else 0)"; \
	"$$tmp/venv/bin/bldcsim" --version; \
	"$$tmp/venv/bin/bldcsim" run paper --quiet --out "$$tmp/paper"; \
	test -s "$$tmp/paper/report.html"; \
	"$$tmp/venv/bin/bldcsim" replay "$$capture" --scenario am32_vimdrones_1404 \
	    --out "$$tmp/replay"; \
	test -s "$$tmp/replay/replay.json"; \
	rc=0; "$$tmp/venv/bin/bldcsim" sweep --scheduler tcp://127.0.0.1:8786 \
	    --out "$$tmp/sweep" 2>"$$tmp/sweep.err" || rc=$$?; \
	cat "$$tmp/sweep.err"; \
	test $$rc -eq 2; grep -q 'pip install "bldcsim\[dask\]"' "$$tmp/sweep.err"; \
	rc=0; "$$tmp/venv/bin/python" -c "import bldcsim.env" 2>"$$tmp/env.err" || rc=$$?; \
	tail -n 1 "$$tmp/env.err"; \
	test $$rc -eq 1; grep -q 'pip install "bldcsim\[gym\]"' "$$tmp/env.err"; \
	echo "wheel-check: ok"

clean:
	rm -rf $(VENV) .numba-cache runs dist site
