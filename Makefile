# PhysField developer commands. Every target builds what it needs from nothing:
# a local .venv with the Python dependencies, and the Rust extension (release build).

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(VIRTUAL_ENV)/bin:$(PATH)

.PHONY: build evolve demo test test-dask-oldest lint docs wheel chromium fmt bench benchmark genomes fuzz crash-trials clean

# pyproject.toml is the one list of dependencies: this prints the runtime ones and those of
# the extras named in $(1).
requirements = $(PY) -c "import sys, tomllib; p = tomllib.load(open('pyproject.toml', 'rb'))['project']; \
	x = p['optional-dependencies']; print('\n'.join(p['dependencies'] + [r for e in sys.argv[1:] for r in x[e]]))" $(1)

$(VENV)/.deps: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip "maturin>=1.9,<2"
	$(call requirements,dev docs plot distributed rl ros viz mavlink) > $(VENV)/requirements.txt
	$(PY) -m pip install --quiet -r $(VENV)/requirements.txt
	touch $@

# The torch extra (a large CUDA build on PyPI): only the tests and `physfield export` need it.
$(VENV)/.torch: $(VENV)/.deps
	$(call requirements,torch ppo) > $(VENV)/requirements-torch.txt
	$(PY) -m pip install --quiet -r $(VENV)/requirements-torch.txt
	touch $@

# Headless Chromium from Debian's packages, where it is missing: the report pages' tests
# render them in a real browser.
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
chromium:
	command -v chromium >/dev/null || { $(SUDO) apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq chromium; }

# Builds the Rust extension in release mode and installs physfield into .venv.
build: $(VENV)/.deps
	maturin develop --release --quiet

# The main job: the paper's GA on 30 s episodes (docs/experiments.md). A finished run is kept;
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

# The documentation site (mkdocs-material, API reference from the docstrings) into site/.
docs: $(VENV)/.deps
	NO_MKDOCS_2_WARNING=1 mkdocs build --strict --quiet

# One abi3 wheel (every CPython >= 3.11), manylinux-tagged, into dist/: installs without Rust.
wheel: $(VENV)/.deps
	rm -rf dist
	maturin build --release --quiet --out dist

test: build lint docs wheel chromium $(VENV)/.torch
	cargo test -p physfield-core
	python -m mypy.stubtest physfield._core
	pytest -q

# The cluster tests on the oldest Dask the distributed extra allows (make test runs them on
# the newest a fresh install resolves): a venv of its own, the package from this tree.
DASK_OLDEST := 2024.8.0
test-dask-oldest: build
	test -x .venv-dask-oldest/bin/python || $(PYTHON) -m venv .venv-dask-oldest
	.venv-dask-oldest/bin/python -m pip install --quiet "dask==$(DASK_OLDEST)" \
		"distributed==$(DASK_OLDEST)" pytest hypothesis psutil \
		$$($(PY) -c "import tomllib; print(' '.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))")
	echo "$(abspath python)" > $$(.venv-dask-oldest/bin/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")/physfield-tree.pth
	.venv-dask-oldest/bin/python -m pytest -q -p no:cacheprovider tests/test_distributed.py tests/test_churn.py

bench: build
	cargo bench -p physfield-core --bench core
	physfield bench
	physfield bench --evolve
	physfield bench --cluster
	physfield bench --envs

# The shipped genomes (python/physfield/genomes/): every recipe evolved again, each best
# genome written back; deterministic, so an unchanged recipe gives the same file.
genomes: build
	python scripts/ship_genomes.py

# The benchmark's full leaderboard (docs/benchmark.md) into runs/benchmark.
benchmark: build
	physfield benchmark --out runs/benchmark --resume

# Reliability trials (README "Reliability"): 10 000 fuzzed configs, and 20 SIGKILLed runs.
fuzz: build
	PHYSFIELD_FUZZ_EXAMPLES=10000 pytest -q -s tests/test_fuzz.py

crash-trials: build
	python scripts/crash_trials.py --trials 20

fmt:
	cargo fmt --all
	ruff format .
	ruff check --fix .

clean:
	rm -rf $(VENV) target
