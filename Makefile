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

.PHONY: setup system-deps demo render test test-fast bench lint clean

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

# The suite less the slow physics tests: a quick inner loop while editing.
test-fast: setup
	$(PY) -m pytest -q -m "not slow"

# Every benchmark, each rewriting its benchmarks/results/ file whole (about 1.5 h on 2
# cores; run it with nothing beside it: several tables are timings).
bench: setup
	$(PY) -m benchmarks.sim --record
	$(PY) -m benchmarks.perception_speed --record
	$(PY) -m benchmarks.table_refine_speed --record
	$(PY) -m benchmarks.viewer --record
	$(PY) -m benchmarks.parallel --record
	$(PY) -m benchmarks.detector --record
	$(PY) -m benchmarks.pose --workers 2 --record
	$(PY) -m benchmarks.grasp --estimators inkl-pose,oracle --seeds 20 --clutter-scenes 20 --workers 2 --record
	$(PY) -m benchmarks.clutter --estimators inkl-pose,oracle --moves --first-seeds 0,100 --workers 2 --record
	$(PY) -m benchmarks.grasp_ceiling --first-seeds 0,100 --workers 2 --record
	$(PY) -m benchmarks.foreign --workers 2 --record

lint: setup
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) .assets out .pytest_cache
