# blade_rig_sim: `make demo` runs the main job, `make test` the whole suite (lint, types, tests).
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# Debian's browser, for the dashboard's tests (playwright drives it; its own downloads are
# not reachable here)
CHROMIUM := /usr/bin/chromium
# Node.js and npm, for the live view's tests by Foxglove's own client and schemas (tests/js)
NPM := /usr/bin/npm
JS_STAMP := tests/js/node_modules/.installed

export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export AMENT_PREFIX_PATH := $(abspath $(VENV))
export FASTRTPS_DEFAULT_PROFILES_FILE := $(abspath config/fastdds_localhost.xml)
export MPLBACKEND := Agg

.PHONY: all venv demo live test test-unit lint typecheck pytest docs check-install bench bench-bags \
	bench-map bench-bifurcation bench-hil soak paper clean

all: test

$(STAMP): requirements.txt requirements-dev.txt requirements-docs.txt setup.py setup.cfg package.xml $(JS_STAMP) | $(CHROMIUM)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==26.3
	$(PY) -m pip install --quiet -r requirements-dev.txt
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	$(PY) -m blade_rig_sim.model.warmup  # compile the presets' kernels once, here
	touch $@

venv: $(STAMP)

$(CHROMIUM):
	apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium

$(NPM):
	apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm

# the versions package-lock.json pins, exactly
$(JS_STAMP): tests/js/package.json tests/js/package-lock.json | $(NPM)
	npm ci --prefix tests/js --no-audit --no-fund --loglevel=error
	touch $@

# the rig in real time with its live view: open the printed address in a browser (Ctrl-C ends)
live: $(STAMP)
	@export ROS_LOG_DIR=$$(mktemp -d) ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-17}; \
	$(VENV)/bin/blade-rig node --live

# the rig, headless, on config/rig.yaml for 20 s of sim time, recording itself; then the analysis
demo: $(STAMP)
	@name=demo-$$(date -u +%Y%m%d-%H%M%S); \
	export ROS_LOG_DIR=$$(mktemp -d) ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-17}; \
	$(VENV)/bin/blade-rig node -p rig.record:=true -p rig.bag_name:=$$name -p rig.duration_s:=20.0 \
	  && $(VENV)/bin/blade-rig bag info bags/$$name | head -7 \
	  && $(VENV)/bin/blade-rig analyze bags/$$name

lint: $(STAMP)
	$(VENV)/bin/ruff check blade_rig_sim tests benches launch examples docs

typecheck: $(STAMP)
	$(VENV)/bin/mypy blade_rig_sim

pytest: $(STAMP)
	ROS_LOG_DIR=$$(mktemp -d) $(PY) -m pytest -q --durations=20 tests examples

# the unit tests alone: no processes, no ROS, no browser, no root (tests/conftest.py holds
# every unmarked test to that); the integration tests are marked `integration`
test-unit: $(STAMP)
	$(PY) -m pytest -q --durations=10 -m "not integration" tests

test: lint typecheck pytest docs check-install

# the docs site into docs/_build/html, warnings as errors (a broken reference, a page outside
# the toctree, a docstring that does not parse), and every example on its pages and in the
# package's docstrings run as a doctest
docs: $(STAMP)
	$(VENV)/bin/sphinx-build -q -E -W --keep-going -b html docs docs/_build/html
	ROS_LOG_DIR=$$(mktemp -d) $(PY) -m pytest -q -p no:cacheprovider --doctest-modules blade_rig_sim \
	  --doctest-glob="*.md" docs/guide
	@echo "docs: open docs/_build/html/index.html"

# `pip install .` (not -e) into a fresh venv gives a working blade-rig that finds its config:
# install_requires alone decides what is installed; requirements.txt only pins the versions
check-install:
	@d=$$(mktemp -d); $(PYTHON) -m venv $$d/venv \
	  && $$d/venv/bin/python -m pip install --quiet --upgrade pip==26.3 \
	  && $$d/venv/bin/python -m pip install --quiet -c requirements.txt . \
	  && (cd $$d && ROS_LOG_DIR=$$d venv/bin/blade-rig simulate --duration 0.5 --out run.npz) \
	  && test -f $$d/run.npz && echo "check-install: pip install . gives a working blade-rig" \
	  && rm -rf $$d

bench: $(STAMP)
	$(PY) benches/bench_kernel.py

# a generated 1-hour 1 kHz rig bag through bag info, replay and analyze: times and peak RSS
bench-bags: $(STAMP)
	$(PY) benches/bench_bags.py --hours 1

# the paper-sized 64 x 64 x 110 s initial-condition map against per-trajectory loops (~10 min)
bench-map: $(STAMP)
	$(PY) benches/bench_icmap.py

# a 400-value bifurcation diagram of 110 s runs, batched, against one run at a time (~3 min)
bench-bifurcation: $(STAMP)
	$(PY) benches/bench_bifurcation.py

# the packaged suppressor under each sensor set and fault: docs/hil/results.json and gust.png
bench-hil: $(STAMP)
	$(PY) benches/bench_hil.py

# an hour at 1 kHz: the rig recording itself, a controller, a recorder; RSS and steps accounted
# for (not part of CI; figures in the README)
soak: $(STAMP)
	$(PY) benches/soak.py --hours 1 --out bags/soak-$$(date -u +%Y%m%d-%H%M%S)

# the full paper report with the C1 calibration, then the other named ONERA sets (~12 min
# each on two cores); see docs/paper-full, docs/paper-calibrated, docs/paper-petot-e2
paper: $(STAMP)
	$(VENV)/bin/blade-rig paper --out docs/paper-full --sensitivity
	$(VENV)/bin/blade-rig paper --out docs/paper-calibrated --onera-set calibrated
	$(VENV)/bin/blade-rig paper --out docs/paper-petot-e2 --onera-set petot-e2

clean:
	rm -rf $(VENV) build *.egg-info docs/_build docs/_generated
