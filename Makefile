# The two commands the README gives. Each sets up its environments on a fresh machine first.
PYTHON ?= python3.11
VENV := .venv
VENV42 := .venv-bpy42
PY := $(VENV)/bin/python

.PHONY: demo test test-fast

# Blender 5.0 (bpy 5.0.1), torch, the tools: everything but the 4.2 check.
$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

# Blender 4.2 LTS (bpy 4.2.x): the add-on's tests run here too.
$(VENV42)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV42)
	$(VENV42)/bin/python -m pip install --quiet -e '.[bpy42]'
	touch $@

demo: $(VENV)/.installed
	$(PY) -m motion_cli.demo

test: $(VENV)/.installed $(VENV42)/.installed
	$(VENV)/bin/ruff check .
	OMP_NUM_THREADS=1 $(PY) -m pytest -q
	node --test tests/flamenco/  # the Flamenco job type (motion_cli/farm/motion-continuation.js)
	$(VENV42)/bin/python -m pytest -q -m bpy

# The fast lane while working (under 3 minutes): lint and every test but the slow ones,
# on Blender 5.0 only. `make test` is the gate CI runs.
test-fast: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -m "not slow"
