# Two commands on a fresh machine: `make demo` and `make test`. Each does all
# set-up itself: Debian packages (when root), the venv with pinned installs,
# and the offline Menagerie Panda.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
INSTALLED := $(VENV)/.installed
PANDA := .assets/menagerie/franka_emika_panda/.verified
TCMALLOC := $(firstword $(wildcard /usr/lib/*/libtcmalloc_minimal.so.4))
export MUJOCO_GL ?= egl

.PHONY: setup system-deps demo render test bench lint clean

setup: system-deps $(INSTALLED) $(PANDA)

system-deps:
	@bash .ci/system-deps.sh

$(INSTALLED): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $@

$(PANDA): $(INSTALLED) sim/menagerie_panda.sha256
	$(PY) -m sim.menagerie
	touch $@

demo: setup
	$(PY) -m grasping.cli pick --seed 0 --objects 5 --out out/demo

test: setup
	$(PY) -m pytest -q

bench: setup
	$(PY) -m benchmarks.sim
	$(PY) -m benchmarks.perception_speed
	$(PY) -m benchmarks.detector
	$(PY) -m benchmarks.table_refine_speed
	$(PY) -m benchmarks.grasp
	$(PY) -m benchmarks.viewer

lint: setup
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) .assets out .pytest_cache
