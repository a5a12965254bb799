# Two commands do all the set-up on a fresh machine: `make demo` and `make test`.
VENV    := .venv
PY      := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))
PYTEST_FLAGS ?= -q

.PHONY: all build web demo test test-rust test-python test-web bench clean

all: build

$(VENV)/.deps: requirements-dev.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements-dev.txt
	touch $@

# The selector's page (web/, TypeScript + Vite) built into the package; npm ci only when the
# lock file changes.
STATIC  := src/toposlice/web/static/index.html
WEB_SRC := $(wildcard web/src/*.ts web/src/*.css) web/index.html web/vite.config.ts web/tsconfig.json

web/node_modules/.stamp: web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund --loglevel=error
	touch $@

$(STATIC): web/node_modules/.stamp $(WEB_SRC)
	cd web && npx tsc --noEmit && npx vite build --logLevel warn

web: $(STATIC)

# Builds the Rust extension (release) and the page, and installs the package into .venv (editable).
build: $(VENV)/.deps $(STATIC)
	$(VENV)/bin/maturin develop --release -q

demo: build
	$(VENV)/bin/toposlice tables
	$(VENV)/bin/toposlice demo --output demo-output

test-rust:
	cargo test --workspace --locked

# pytest exits 5 when it collects no test: make treats that (like any non-zero) as a failure.
test-python: build
	$(PY) -m pytest $(PYTEST_FLAGS)

test-web: web/node_modules/.stamp
	cd web && npx vitest run

test: test-rust test-web test-python

$(VENV)/.bench-deps: benchmarks/requirements.txt $(VENV)/.deps
	$(PY) -m pip install -q -r benchmarks/requirements.txt
	touch $@

bench: build $(VENV)/.bench-deps
	$(PY) benchmarks/enumeration.py
	$(PY) benchmarks/loading.py
	$(PY) benchmarks/ranking.py
	$(PY) benchmarks/topology_accuracy.py
	cd benchmarks && ../$(PY) constraints.py && ../$(PY) tiling.py
	$(PY) benchmarks/reconstruction.py
	cd benchmarks && ../$(PY) surface_accuracy.py && ../$(PY) surface_sweep.py
	$(PY) benchmarks/masks.py
	$(PY) benchmarks/batch.py
	$(PY) benchmarks/peers.py
	$(PY) benchmarks/whole_stack_real.py

clean:
	rm -rf target $(VENV) src/toposlice/*.so web/node_modules src/toposlice/web/static
