# Everything a fresh machine needs: `make demo` (the main job) and `make test` (the whole suite).
# Both create .venv, install the pinned dependencies and the package, and set AMENT_PREFIX_PATH.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV ?= .venv
VPY := $(VENV)/bin/python
export AMENT_PREFIX_PATH := $(abspath $(VENV))
# Each test run gets its own DDS domain and stays on this machine, so parallel runs don't hear each other.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
PYTEST_ARGS ?=

.PHONY: all venv install test demo lint bench clean

all: test

$(VENV)/.deps-installed: requirements.txt constraints.txt
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt
	@touch $@

venv: $(VENV)/.deps-installed

# A real (non-editable) install: it is what puts lib/hoap3_walk/<node> and the ament index marker in the venv.
install: venv
	$(VPY) -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall --no-build-isolation .
	@rm -rf build *.egg-info

test: install
	$(VPY) -m ruff check hoap3_walk test
	$(VPY) -m pytest $(PYTEST_ARGS)

demo: install
	$(VENV)/bin/hoap3-walk demo

lint: venv
	$(VPY) -m ruff check hoap3_walk test
	$(VPY) -m ruff format --check hoap3_walk test

bench: install
	mkdir -p runs/bench
	for name in $$($(VENV)/bin/hoap3-walk bench --list); do $(VENV)/bin/hoap3-walk bench $$name --json runs/bench/$$name.json || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
