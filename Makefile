# Two commands do all the set-up: `make run` and `make test` (see README.md).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
PACKAGES := src/socialdqn_common src/sim_human src/hri_perception src/pepper_bridge src/socialdqn_data src/socialdqn_agent \
            src/socialdqn_referee
STAMP := $(VENV)/.installed

# Every ROS process started from here stays on this machine, in its own domain.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42

.PHONY: install run test browser foxglove lint bench paper clean

install: $(STAMP)

# The interface packages (rosidl) built from msg_defs/ into the venv.
INTERFACES := $(wildcard msg_defs/*/package.xml msg_defs/*/CMakeLists.txt msg_defs/*/msg/*.msg)

$(STAMP): requirements.txt requirements-nodeps.txt tools/build-interfaces.sh $(INTERFACES) \
          $(foreach p,$(PACKAGES),$(p)/setup.py $(p)/package.xml)
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV) || { \
	  echo "error: could not create $(VENV); on Debian/Ubuntu: apt-get install python3-venv" >&2; exit 1; }
	$(BIN)/python -m pip install --disable-pip-version-check -q --upgrade pip
	$(BIN)/python -m pip install --disable-pip-version-check -r requirements.txt
	$(BIN)/python -m pip install --disable-pip-version-check --no-deps -r requirements-nodeps.txt
	$(BIN)/python -m pip install --disable-pip-version-check --no-deps $(foreach p,$(PACKAGES),-e $(p))
	tools/build-interfaces.sh $(VENV)
	@touch $@

# make run: the fast preset trained in the flat style (the teacher, runs/<time>/), then distilled into
# a randomized-style student (runs/latest), the configuration that transfers best (docs/transfer.md).
# The pair is one try of the gate: a teacher under +8 greedy in its own style, or its student under +8
# in its, is followed by a new teacher with the next seed, at most three tries (docs/transfer.md,
# "Keeping a failed draw out of make run")
GATE := --min-return 8 --tries 3
run: $(STAMP)
	$(BIN)/socialdqn train --preset fast --set env.camera_style=flat --distill $(GATE)
	$(BIN)/socialdqn evaluate runs/latest
	$(BIN)/socialdqn report runs/latest

paper: $(STAMP)
	$(BIN)/socialdqn train --preset paper
	$(BIN)/socialdqn evaluate runs/latest
	$(BIN)/socialdqn report runs/latest

test: $(STAMP) browser foxglove
	$(BIN)/python -m pytest

# Foxglove's bag reader stack (npm, exact versions from the lock file) for the test that opens a
# recorded bag with it; reinstalled when the lock file changes.
FOXGLOVE := tools/foxglove-reader
foxglove: $(FOXGLOVE)/node_modules/.package-lock.json

$(FOXGLOVE)/node_modules/.package-lock.json: $(FOXGLOVE)/package.json $(FOXGLOVE)/package-lock.json
	@command -v npm >/dev/null || { echo "error: npm is needed for the bag tests; on Debian/Ubuntu: apt-get install nodejs npm" >&2; exit 1; }
	npm ci --prefix $(FOXGLOVE) --no-fund --no-audit --loglevel=error

# Debian's chromium and chromedriver for the referee page's browser tests (installed when missing).
browser:
	@tools/ensure-browser.sh

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python bench/sim_speed.py
	$(BIN)/python bench/replay_memory.py
	$(BIN)/python bench/learner_speed.py
	$(BIN)/python bench/recorder_write.py
	$(BIN)/python bench/agent_latency.py
	$(BIN)/python bench/graph_throughput.py
	$(BIN)/python bench/perception_speed.py
	$(BIN)/python bench/naoqi_latency.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
