# Two commands for a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: demo test install lint clean interop interop-fixtures

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# The CPU wheel on local disk, first: a plain `torch` would pull a multi-GB CUDA build.
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(PY) -m switchvla.run --scene workstation1

test: $(STAMP)
	$(PY) -m pytest -q -n 2

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) outputs .pytest_cache

# LeRobot 0.6.1 in its own Python 3.12 environment reads, trains on and edits a collected
# dataset, and the project reads it back and resumes it (not part of `make test`).
interop: $(STAMP)
	PROJECT_PY=$(PY) interop/lerobot/run.sh

# Rewrite the LeRobot-made test fixtures (tests/data/fixtures/lerobot-0.6.1).
interop-fixtures: $(STAMP)
	PROJECT_PY=$(PY) interop/lerobot/run.sh fixtures
