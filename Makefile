# Everything a fresh machine needs: `make demo` (the main job) and `make test` (the whole suite).
# Both create .venv, install the pinned dependencies and the package, and set AMENT_PREFIX_PATH.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV ?= .venv
VPY := $(VENV)/bin/python
# every Python file of the project, for ruff's lint and formatter check
PY_SOURCES := hoap3_walk test tools launch setup.py
export AMENT_PREFIX_PATH := $(abspath $(VENV))
# Each test run gets its own DDS domain and stays on this machine, so parallel runs don't hear each other.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
PYTEST_ARGS ?=
# Test modules can run on pytest-xdist workers, each module whole on one (its graph is shared by its tests), each
# worker on a DDS domain of its own (test/conftest.py). 0: one process, the default. With 2 the suite took
# 15 min of pytest in a clean clone instead of 16.5-18, but two graphs side by side load a 2-core machine to 7
# and the walking graphs do not hold up under it yet (README, "Known issues").
TEST_WORKERS ?= 0
# Every test's time, for `tools/test_times.py` (which modules the suite's minutes go to).
TEST_REPORT ?= $(VENV)/last-test-run.xml

.PHONY: all venv install interfaces-toolchain test demo lint bench clean

all: test

$(VENV)/.deps-installed: requirements.txt constraints.txt
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt
	@touch $@

venv: $(VENV)/.deps-installed

# A real (non-editable) install: it is what puts lib/hoap3_walk/<node> and the ament index marker in the venv.
# First the interface packages (hoap3_walk_msgs, and tf2_msgs where none is installed), built with the rosidl
# wheels; only when their sources or the wheels changed (stamps in .venv/build/interfaces). They need a C/C++
# compiler and the Python headers: checked before anything is installed when they were never built here.
install: interfaces-toolchain venv
	$(VPY) tools/build_interfaces.py
	@$(MAKE) --no-print-directory $(VENV)/.package-installed

# The package is installed again only when what it installs changed: a reinstall rewrites the files, and the
# planner's compiled search (numba, cached beside its source) would be compiled again each time (~30 s of CPU).
# Then the search is compiled for both copies at once: the installed one (nodes and hoap3-walk started
# anywhere) and the source tree's (the tests, and node processes started from the repository root, import it).
PACKAGE_FILES := setup.py setup.cfg package.xml $(shell find hoap3_walk scripts config urdf launch resource -type f \
	-not -path '*/__pycache__/*' -not -name '*.pyc' 2>/dev/null)
$(VENV)/.package-installed: $(PACKAGE_FILES) $(VENV)/.deps-installed
	$(VPY) -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall --no-build-isolation .
	@rm -rf build *.egg-info
	(cd / && $(abspath $(VPY)) -c "from hoap3_walk.planning.planner import warm_up; warm_up()") & \
	$(VPY) -c "from hoap3_walk.planning.planner import warm_up; warm_up()"; status=$$?; wait $$! && exit $$status
	@touch $@

interfaces-toolchain:
	@test -f $(VENV)/build/interfaces/hoap3_walk_msgs.stamp || $(PYTHON) tools/build_interfaces.py --check-toolchain

# mypy checks the core (the files listed in pyproject.toml); its cache in .mypy_cache keeps a rerun to about a second.
test: install
	$(VPY) -m ruff check $(PY_SOURCES)
	$(VPY) -m ruff format --check $(PY_SOURCES)
	$(VPY) -m mypy
	$(VPY) -m pytest -n $(TEST_WORKERS) --dist loadfile --junitxml=$(TEST_REPORT) $(PYTEST_ARGS)

demo: install
	$(VENV)/bin/hoap3-walk demo

lint: venv
	$(VPY) -m ruff check $(PY_SOURCES)
	$(VPY) -m mypy
	$(VPY) -m ruff format --check $(PY_SOURCES)

bench: install
	mkdir -p runs/bench
	for name in $$($(VENV)/bin/hoap3-walk bench --list); do $(VENV)/bin/hoap3-walk bench $$name --json runs/bench/$$name.json || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache
