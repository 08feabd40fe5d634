# Quick start: `make serve` (the app at http://127.0.0.1:8080) and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
# uv installs the packages (in seconds where pip takes minutes: it downloads in parallel); pinned, like ruff.
# --compile-bytecode writes their .pyc files as pip does: where PYTHONDONTWRITEBYTECODE is set, nothing else
# does, and every process would compile numpy, scipy, numba and pydantic from source (2.5 s a command).
UV     := $(VENV)/bin/uv pip install --quiet --compile-bytecode --python $(PY)
HOST   ?= 127.0.0.1
PORT   ?= 8080
MAP    ?=
SESSIONS ?= private

.PHONY: serve test bench results install chromium clean mutation

$(VENV)/bin/python:
	$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "uav-aco needs Python 3.11+"'
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet uv==0.13.15

$(VENV)/.installed: $(VENV)/bin/python pyproject.toml
	$(UV) -e .
	$(PY) -m planner.warmup
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed
	$(UV) -e '.[test,bench]'
	$(VENV)/bin/uv pip install --quiet --python $(PY) -e '.[mavlink]'  # no --compile-bytecode: pymavlink's 88 MB of dialects
	touch $@

install: $(VENV)/.installed

# Chromium from Debian's packages, for the browser tests (never a downloaded browser).
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq chromium >/dev/null; }

serve: $(VENV)/.installed
	$(VENV)/bin/uav-aco serve $(MAP) --host $(HOST) --port $(PORT) --sessions $(SESSIONS)

test: $(VENV)/.installed-test chromium
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy planner app
	$(PY) -m pytest -n 2 --dist loadgroup -q

# Mutation testing of the planner core: hand-written wrong equations must fail the tests (see tests/mutation/mutate.py).
mutation: $(VENV)/.installed-test
	$(PY) tests/mutation/mutate.py

bench: $(VENV)/.installed-test
	$(PY) -m benchmarks.run

results: $(VENV)/.installed-test
	$(VENV)/bin/uav-aco results

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
