# lfdbook: every target sets up .venv from environment.lock when it is missing or stale.
#
#   make book        execute changed notebooks (PROFILE=quick) and build book/_build/html
#   make test        unit tests + every notebook under papermill (smoke) + the rendered book
#   make lab         JupyterLab; the .py notebook sources open as notebooks
#   make reproduce   every notebook with PROFILE=full (writes results/*.json); RUNNER=ray
#                    runs the trainings on Ray, NOTEBOOKS="04c_baxter_obstacle ..." picks some
#   make robustness  every notebook's quick run with SEED = 0, 1, 2 (results/robustness.json)
#   make lint        ruff over lfdbook, tests, notebooks, benchmarks
#   make lock        re-resolve environment.lock from pyproject.toml (pip-compile)
#   make clean       remove build products (keeps .venv and caches); make distclean: all

SHELL := /bin/bash
.DEFAULT_GOAL := help

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.lfdbook-installed
PROFILE ?= quick
PYTEST_ARGS ?=
# make test runs pytest on two workers (pytest-xdist), one torch thread each; each test file stays on
# one worker and the notebooks go first (tests/conftest.py).  PYTEST_WORKERS=0 runs it serially.
PYTEST_WORKERS ?= 2
# make book executes two notebooks at a time (one torch thread each); BOOK_JOBS=1 runs them in turn.
BOOK_JOBS ?= 2
# The engine of every grid of trainings (lfdbook.runner): local (the default) or ray (a local Ray
# instance, or the cluster at RAY_ADDRESS); make reproduce NOTEBOOKS=... runs only those.
RUNNER ?= local
export LFDBOOK_RUNNER := $(RUNNER)
NOTEBOOKS ?=
PYTEST_XDIST = $(if $(filter 0,$(PYTEST_WORKERS)),,-n $(PYTEST_WORKERS) --dist loadgroup --no-loadscope-reorder)

# MathJax for offline math, from the npm registry at setup time (pinned and checked).
MATHJAX_VERSION := 3.2.2
MATHJAX_SHA256 := 1b9c0a1c44df864e915690558e72adb9cc5203360daefd385084ced3b6c64c09
MATHJAX := .cache/mathjax/es5/tex-chtml.js

# Headless defaults for everything started from here (the package sets them too).
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl
export TQDM_MININTERVAL ?= 5

.PHONY: help setup book test lab reproduce robustness lint lock clean distclean mathjax

help:
	@sed -n '2,12p' Makefile | sed 's/^# \{0,1\}//'

$(STAMP): environment.lock environment.nodeps.lock pyproject.toml
	@echo "[make] setting up $(VENV) from environment.lock"
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps -r environment.nodeps.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	scripts/pip-check $(PY)
	@touch $(STAMP)

setup: $(STAMP) $(MATHJAX)

$(MATHJAX):
	@echo "[make] fetching mathjax@$(MATHJAX_VERSION) from the npm registry"
	@mkdir -p .cache/mathjax-dl
	cd .cache/mathjax-dl && npm pack --silent mathjax@$(MATHJAX_VERSION) >/dev/null
	echo "$(MATHJAX_SHA256)  .cache/mathjax-dl/mathjax-$(MATHJAX_VERSION).tgz" | sha256sum -c --quiet
	rm -rf .cache/mathjax && mkdir -p .cache/mathjax
	tar -xzf .cache/mathjax-dl/mathjax-$(MATHJAX_VERSION).tgz -C .cache/mathjax \
	    --strip-components=1 package/es5 package/LICENSE
	@test -f $(MATHJAX)

mathjax: $(MATHJAX)

book: setup
	$(PY) -m lfdbook.book.harness book --profile $(PROFILE) --out book --jobs $(BOOK_JOBS)

test: setup
	scripts/offline $(PY) -m pytest $(PYTEST_XDIST) $(PYTEST_ARGS)

lab: setup
	JUPYTERLAB_SETTINGS_DIR=$(CURDIR)/.jupyter/lab/user-settings \
	MPLBACKEND=module://matplotlib_inline.backend_inline \
	$(VENV)/bin/jupyter lab --notebook-dir=$(CURDIR) $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS)

reproduce: setup
	$(PY) -m lfdbook.book.harness execute --profile full $(NOTEBOOKS)

# Every notebook's quick run under SEED = 0, 1 and 2 -> results/robustness.json (unchanged runs reused).
robustness: setup
	$(PY) -m lfdbook.book.harness robustness --profile quick --seeds 0 1 2 --jobs $(BOOK_JOBS) $(NOTEBOOKS)

lint: setup
	$(VENV)/bin/ruff check lfdbook tests notebooks benchmarks

# Re-resolve the lock from pyproject.toml.  Keeps current pins that still satisfy the ranges;
# `make lock UPGRADE=1` moves every package to the newest allowed release.
lock: $(STAMP)
	$(VENV)/bin/pip-compile --quiet --allow-unsafe --strip-extras --extra book --extra dev \
	    --no-emit-index-url --no-emit-find-links $(if $(UPGRADE),--upgrade) \
	    --output-file environment.lock pyproject.toml

clean:
	rm -rf build book/_build .pytest_cache .ruff_cache

distclean: clean
	rm -rf $(VENV) .cache
