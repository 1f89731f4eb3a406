# The two commands of the README (each builds .venv/ on a fresh machine first):
#   make demo   - the paper's case study end to end
#   make test   - every test
# `make bench` runs the benchmark scripts (not timed tests).
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
export ROS_LOG_DIR := $(CURDIR)/.ros_log
export XDG_CONFIG_HOME := $(CURDIR)/.xdg/config
export XDG_DATA_HOME := $(CURDIR)/.xdg/data
export XDG_CACHE_HOME := $(CURDIR)/.xdg/cache

.PHONY: env demo test bench screenshots clean

env:
	bash scripts/bootstrap.sh --with-rerun

demo: env
	$(PY) -m mlg_ros.demo

test: env
	$(PY) -m pytest -q -n auto --maxprocesses 4 --dist loadfile --basetemp=$(CURDIR)/.pytest_tmp tests

AUTO_PY ?= /tmp/autovenv/bin/python

bench: env
	$(PY) bench/bench_solver.py
	$(PY) bench/bench_ros_load.py
	@if [ -x "$(AUTO_PY)" ]; then $(AUTO_PY) bench/bench_auto.py; \
	else echo "bench_auto: no bifpy venv at $(AUTO_PY) (see bench/README_auto.md); skipped"; fi

# PNGs of the rerun replay (a branch and a psi_d family at three points of the retraction) in
# docs/figures; needs a Vulkan driver (see docs/replay.md).
screenshots: env
	$(PY) scripts/screenshots.py

clean:
	rm -rf .pytest_tmp .ros_log .xdg
