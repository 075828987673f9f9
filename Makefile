# Entry points of the workspace. Every recipe runs in bash with env.sh sourced.
#   make setup   install .venv (ROS 2 Jazzy wheels unless Jazzy is sourced) and colcon build
#   make demo    setup, then the paper's experiment end to end into out/demo (docs/demo.md);
#                DEMO_ARGS=--short for the short line, DEMO_OUT=dir for another folder
#   make lint    setup, then ruff (lint + format check) and mypy on src/
#   make test    setup, lint, then pytest tests
#   make bench   setup, then benchmarks/run_all.py
#   make clean   remove build/ install/ log/   (make distclean also removes .venv/)
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := test

ENV := source ./env.sh

.PHONY: setup demo lint test bench clean distclean

setup:
	./scripts/setup.sh

DEMO_OUT ?= out/demo
DEMO_ARGS ?=

# Discovery stays on this host; a ROS_DOMAIN_ID already set is kept (env.sh picks one otherwise).
demo: setup
	$(ENV) && export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID="$${ROS_DOMAIN_ID:-77}" && \
	  install/hybrid_bringup/lib/hybrid_bringup/demo $(DEMO_OUT) $(DEMO_ARGS)

lint: setup
	$(ENV) && ruff check . && ruff format --check . && mypy -p hybrid_description -p hybrid_kinematics -p hybrid_trajectory -p epos2_driver -p epos2_sim -p hybrid_bringup

test: setup lint
	$(ENV) && ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST python -m pytest tests -q --reruns 3 --reruns-delay 1

bench: setup
	$(ENV) && python benchmarks/run_all.py

clean:
	rm -rf build install log .pytest_cache .hypothesis

distclean: clean
	rm -rf .venv
