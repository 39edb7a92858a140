# PhysField developer commands. Every target builds what it needs from nothing:
# a local .venv with the Python dependencies, and the Rust extension (release build).

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(VIRTUAL_ENV)/bin:$(PATH)

.PHONY: build evolve demo test lint fmt bench clean

$(VENV)/.deps: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "maturin>=1.9,<2" numpy "pydantic>=2.6" "tomli-w>=1.0" "click>=8.1" "cma>=3.3" "matplotlib>=3.7" \
		"pytest>=8" "hypothesis>=6.100" "ruff==0.17.7" "mypy>=1.10"
	touch $@

# The torch extra (a large CUDA build on PyPI): only the tests and `physfield export` need it.
$(VENV)/.torch: $(VENV)/.deps
	$(PY) -m pip install --quiet "torch>=2.2"
	touch $@

# Builds the Rust extension in release mode and installs physfield into .venv.
build: $(VENV)/.deps
	maturin develop --release --quiet

# The main job: the paper's GA on 30 s episodes (SPEC section 3). A finished run is kept;
# run it again elsewhere with `physfield evolve --out DIR`.
evolve: build
	physfield evolve --preset paper-30s --out runs/demo
	physfield plot runs/demo

demo: build
	physfield simulate --preset paper --random --seed 0 --out runs/demo-episode

lint: $(VENV)/.deps
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	ruff check .
	ruff format --check .

test: build lint $(VENV)/.torch
	cargo test -p physfield-core
	python -m mypy.stubtest physfield._core
	pytest -q

bench: build
	cargo bench -p physfield-core --bench core
	python -m physfield.bench
	python -m physfield.bench --evolve

fmt:
	cargo fmt --all
	ruff format .
	ruff check --fix .

clean:
	rm -rf $(VENV) target
