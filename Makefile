# The two quick-start commands: `make run` and `make test`. Both create .venv at the repo root when
# it is missing and install every distribution of this repo with pinned third-party versions, then
# compile every kernel once into Taichi's cache (python -m mazex.core.warm). The sources are compiled
# to bytecode too: editable installs get none, and where PYTHONDONTWRITEBYTECODE is set Python would
# compile them again in every process (about 0.07 s of each explore run).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DISTS := kernels core cli $(sort $(wildcard plugins/*))
PYPROJECTS := $(foreach d,$(DISTS),$(d)/pyproject.toml)

.PHONY: run test install bench calibrate figures clean

install: $(STAMP)

$(STAMP): requirements.lock $(PYPROJECTS)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation $(foreach d,$(DISTS),-e $(d))
	$(PY) -m compileall -q $(foreach d,$(DISTS),$(d)/src) >/dev/null
	$(PY) -m mazex.core.warm
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/explore run

# the suite runs on up to four cores (pytest-xdist; one test file per worker, longest files first:
# tests/conftest.py); `make test TEST_WORKERS=0` runs it in this process
TEST_WORKERS ?= $(shell n=$$(nproc 2>/dev/null || echo 1); [ $$n -gt 4 ] && n=4; echo $$n)

test: $(STAMP)
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadfile

calibrate: $(STAMP)
	$(PY) benchmarks/calibrate.py

figures: $(STAMP)
	$(PY) benchmarks/figures.py

bench: $(STAMP)
	$(PY) benchmarks/kernels.py

clean:
	rm -rf $(VENV)
