# One entry point for users and CI. Every target depends on `setup` (idempotent, fast
# when nothing changed). Rust builds once, in release: tract is slow to build and very
# slow when unoptimised, so tests share the release build of awda-run.
SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
APT_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libgles2
export MUJOCO_GL := egl
export PYOPENGL_PLATFORM := egl
CARGO := cargo

.PHONY: help setup apt test test-rust test-python lint demo train eval bench

help:
	@echo "make demo   the shipped model does a held-out task through awda-run"
	@echo "make test   everything CI checks"
	@echo "make train  data (if missing), then the cpu preset, then ONNX export"
	@echo "make eval   held-out evaluation of a model (MODEL=...)"
	@echo "make bench  the benchmarks of docs/BENCHMARKS.md"

setup: apt $(STAMP)

# Offscreen MuJoCo rendering needs Mesa's EGL. Installed when root, else printed.
apt:
	@missing=$$(for p in $(APT_PACKAGES); do dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing $$missing"; apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else \
	    echo "missing Debian packages; run: sudo apt-get update && sudo apt-get install -y $$missing"; exit 1; \
	  fi; \
	fi

$(STAMP): trainer/pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e 'trainer[dev]'
	touch $@

test: setup lint test-rust test-python

lint: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings
	$(VENV)/bin/ruff check trainer
	$(VENV)/bin/ruff format --check trainer

test-rust: setup
	$(CARGO) build --release --workspace
	$(CARGO) test --release --workspace

test-python: setup
	$(VENV)/bin/pytest -q trainer/tests

demo: setup
	@test -f models/metaworld-cpu.onnx || { echo "no shipped model in models/ yet: run 'make train' first"; exit 1; }
	$(PY) -m awda.cli demo

train: setup
	$(PY) -m awda.cli train --preset cpu --make

eval: setup
	$(PY) -m awda.cli eval --model $(or $(MODEL),models/metaworld-cpu.onnx) --tasks heldout

bench: setup
	$(PY) -m awda.data.bench
