# Two commands do all the set-up on a fresh machine: `make demo` and `make test`.
VENV    := .venv
PY      := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))
PYTEST_FLAGS ?= -q

.PHONY: all build demo test test-rust test-python bench clean

all: build

$(VENV)/.deps: requirements-dev.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements-dev.txt
	touch $@

# Builds the Rust extension (release) and installs the package into .venv (editable).
build: $(VENV)/.deps
	$(VENV)/bin/maturin develop --release -q

demo: build
	$(VENV)/bin/toposlice tables
	$(VENV)/bin/toposlice demo --output demo-output

test-rust:
	cargo test --workspace --locked

# pytest exits 5 when it collects no test: make treats that (like any non-zero) as a failure.
test-python: build
	$(PY) -m pytest $(PYTEST_FLAGS)

test: test-rust test-python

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

clean:
	rm -rf target $(VENV) src/toposlice/*.so
