# hip_reflex: every target sets itself up from a fresh clone (Python 3.11 only).
#   make test    venv + colcon build + the whole test suite against install/
#   make demo    the push-recovery demo (writes demo_out/)
#   make bench   every benchmark; writes docs/benchmarks.md and .json
#   make shell   a bash with the venv and install/ sourced
#   make clean   remove build output (build/ install/ log/ demo_out/)
#   make distclean  clean, and the venv too

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
VENV_STAMP := $(VENV)/.requirements.stamp
BUILD_STAMP := install/.build.stamp
# Keep ROS traffic on this machine and off other people's graphs.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42
# Sources that go into the colcon install.
PKG_SOURCES := package.xml setup.py setup.cfg resource/hip_reflex \
	$(shell find hip_reflex sim_bridge config launch -type f \
	  -not -path '*/__pycache__/*' -not -name '*.pyc' 2>/dev/null)
# Runs a command inside the venv with the colcon install sourced.
IN_ENV := source scripts/env.sh &&

.PHONY: test demo bench shell build venv clean distclean

venv: $(VENV_STAMP)
$(VENV_STAMP): requirements.txt
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) on PATH"; exit 1; }
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r requirements.txt
	@touch $@

build: $(BUILD_STAMP)
$(BUILD_STAMP): $(VENV_STAMP) $(PKG_SOURCES)
	source $(VENV)/bin/activate && colcon --log-base log build --paths . \
	  --build-base build --install-base install --event-handlers console_direct-
	@touch $@

test: $(BUILD_STAMP)
	$(IN_ENV) HIP_REFLEX_REQUIRE_INSTALL=1 pytest -q -p no:cacheprovider test/

demo: $(BUILD_STAMP)
	$(IN_ENV) python scripts/demo.py

bench: $(BUILD_STAMP)
	$(IN_ENV) python benchmarks/run_all.py

shell: $(BUILD_STAMP)
	@echo "hip_reflex shell: venv + install/ sourced, ROS_DOMAIN_ID=$$ROS_DOMAIN_ID (exit to leave)"
	@bash --rcfile scripts/env.sh -i

clean:
	rm -rf build install log demo_out .pytest_cache
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
