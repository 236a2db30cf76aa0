# Two commands set everything up on a fresh machine: `make serve` and `make test`.
# Both install from requirements.lock (exact versions for Python 3.11-3.13); `make lock`
# refreshes it from pyproject.toml's ranges.
VENV ?= .venv
# Python keeps each module's compiled bytecode in __pycache__. Where the environment asks it not
# to (PYTHONDONTWRITEBYTECODE, set on some machines), every process the tests start (servers,
# report processes, the command line) compiles scikit-learn, SciPy and the app again: about 7 s
# of CPU each, most of a server's start. The install also compiles the libraries' bytecode
# (--compile-bytecode, about 25 s), so the command line starts without compiling them even where
# PYTHONDONTWRITEBYTECODE is set; CI, which writes the caches as it goes, passes COMPILE=.
unexport PYTHONDONTWRITEBYTECODE
COMPILE ?= --compile-bytecode
PYTHON ?= python3
BIN := $(VENV)/bin
# The extras make, CI and the lock cover (the image installs the core and render only).
EXTRAS ?= dev,render,dask
LOCK := requirements.lock

# uv (the version the lock pins) installs the locked versions; pip would too, more slowly:
# `pip install -c requirements.lock -e '.[dev,render,dask]'`.
$(BIN)/.installed: pyproject.toml $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet "$$(grep '^uv==' $(LOCK))"
	$(BIN)/uv pip install --quiet $(COMPILE) --python $(BIN)/python -c $(LOCK) \
	  -e '.[$(EXTRAS)]'
	touch $@

.PHONY: install serve demo test lint lock
install: $(BIN)/.installed

# Every extra, resolved once for all supported Pythons (markers pick per interpreter). uv is the
# version the lock itself pins.
lock:
	test -x $(BIN)/uv || { $(PYTHON) -m venv $(VENV) \
	  && $(BIN)/pip install --quiet "$$(grep '^uv==' $(LOCK))"; }
	$(BIN)/uv pip compile --quiet --universal --python-version 3.11 \
	  $(foreach extra,$(subst $(comma), ,$(EXTRAS)),--extra $(extra)) pyproject.toml -o $(LOCK)

comma := ,

# Clips are pre-rendered once (cached in var/clips; later starts skip them), so no participant
# waits on a render.
serve: install
	$(BIN)/afs-study render --protocol kinova_delivery --jobs 2
	$(BIN)/afs-study serve

demo: install
	$(BIN)/afs-study demo

lint: install
	$(BIN)/ruff check app tests benchmarks

# axe-core, which the browser tests inject into the pages (pinned by tests/e2e/package-lock.json).
tests/e2e/node_modules/.package-lock.json: tests/e2e/package-lock.json
	cd tests/e2e && npm ci --no-audit --no-fund --loglevel=error

# Two workers (pytest-xdist, `--dist loadgroup`: the browser tests in two groups), each with its own
# PostgreSQL database (tests/conftest.py); then the tests marked `serial`, alone. The slowest
# 25 are named at the end of the first run. PYTEST_ARGS narrows both (e.g. to a folder).
WORKERS ?= 2
PYTEST_ARGS ?=
test: lint tests/e2e/node_modules/.package-lock.json
	$(BIN)/pytest -n $(WORKERS) --dist loadgroup -m "not serial" --durations=25 $(PYTEST_ARGS)
	$(BIN)/pytest -m serial $(PYTEST_ARGS) || [ $$? -eq 5 ]
