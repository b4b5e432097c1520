# The two commands the README gives. Each sets up .venv on a fresh machine first.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m motion_core.demo

test: $(STAMP)
	$(VENV)/bin/ruff check motion_core blender_addon sample_rigs tests benchmarks build_addon.py
	$(PY) -m pytest -q
