# fiberdem: `make test` (set-up + pytest), `make study` (the cross-validation study), `make bench`.
# On a fresh Debian machine every target does its own set-up: the virtual environment .venv/, the
# package, and LIGGGHTS and YADE from Debian (as root; otherwise the exact command is printed).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: help setup engines test test-fast study bench clean-results

help:  ## list the targets
	@grep -hE '^[a-zA-Z0-9_.-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | sort

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,study]'
	touch $@

setup: $(STAMP) engines  ## virtual environment, package, engines

engines:  ## install LIGGGHTS and YADE from Debian when missing (as root)
	@bash scripts/install_engines.sh

test: setup  ## run the whole test suite (engine tests included)
	$(PY) -m pytest -q

test-fast: $(STAMP)  ## the native-engine tests only
	$(PY) -m pytest -q -m "not liggghts and not yade and not slow"
