# One entry point for users and CI. Every target depends on `setup` (idempotent, fast
# when nothing changed). Rust builds once, in release: tract is slow to build and very
# slow when unoptimised, so tests share the release build of awda-run. `cargo test`
# reuses `cargo build`'s tract only while the dev-dependencies ask no other features of
# the crates both use: .ci/features-aligned (in lint) checks that.
SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
ROBOSUITE := $(shell grep -o '"robosuite==[0-9.]*"' trainer/pyproject.toml | tr -d '"')
APT_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libgles2
export MUJOCO_GL := egl
export PYOPENGL_PLATFORM := egl
CARGO := cargo

.PHONY: help setup apt test test-rust test-python test-e2e lint demo train eval bench fuzz train-pick-place eval-pick-place deploy

help:
	@echo "make demo   the shipped model does a held-out task through awda-run"
	@echo "make test   everything CI checks"
	@echo "make train  data (if missing: the hour set), 60 minutes of the cpu preset, then ONNX export"
	@echo "make eval   held-out evaluation of a model (MODEL=...)"
	@echo "make bench  the benchmarks of docs/BENCHMARKS.md"
	@echo "make fuzz   the frame decoder (cargo-fuzz) and the session fuzzer (not in make test)"
	@echo "make deploy the robot's binary (NNEF only, LTO) and the shipped model converted for it"
	@echo "make train-pick-place / eval-pick-place  the robosuite family (Sawyer demos, Panda)"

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
	# robosuite pins mink (numpy < 2) for a robot we do not use: installed without its
	# dependencies; the ones it needs are pinned in pyproject.toml.
	$(PY) -m pip install -q --no-deps $(ROBOSUITE)
	touch $@

test: setup lint test-rust test-python test-e2e

lint: setup
	$(CARGO) fmt --all --check
	.ci/features-aligned
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings
	$(VENV)/bin/ruff check trainer
	$(VENV)/bin/ruff format --check trainer

test-rust: setup
	$(CARGO) build --release --workspace
	$(CARGO) test --release --workspace
	bash runtime/probe/check.sh

test-python: setup test-rust
	$(VENV)/bin/pytest -q trainer/tests

# End to end, asserting outcomes (python -m awda.eval.checks; `awda eval` itself exits
# non-zero on any fault): a quick model trained and exported, then a two-episode
# held-out evaluation through awda-run without faults and with its plans inside the
# workspace; a Meta-World oracle episode of pick-place-wall that succeeds by a grasp and
# a carry; the shipped model's golden sessions replayed bit for bit.
CI_OUT := out/ci
AWDA_RUN_BIN := $(or $(CARGO_TARGET_DIR),target)/release/awda-run
CHECK := $(PY) -m awda.eval.checks
test-e2e: setup test-rust
	rm -rf $(CI_OUT) && mkdir -p $(CI_OUT) && date +%s > $(CI_OUT)/started
	$(PY) -m awda.cli train --preset quick --synthetic --data $(CI_OUT)/synth --run-dir $(CI_OUT)/run --export-to $(CI_OUT)/quick.onnx
	$(PY) -m awda.cli data metaworld --split eval --preset quick --per-task 2 --tasks button-press-v3 --workers 1 --out $(CI_OUT)/data
	$(PY) -m awda.cli eval --model $(CI_OUT)/quick.onnx --tasks button-press --episodes 2 --data $(CI_OUT)/data --out $(CI_OUT)/eval
	$(CHECK) $(CI_OUT)/eval --episodes 2 --workspace profiles/metaworld-sawyer.toml
	$(PY) -m awda.cli eval --oracle --tasks pick-place-wall --episodes 1 --no-pictures --out $(CI_OUT)/oracle
	$(CHECK) $(CI_OUT)/oracle --episodes 1 --success --primitives Move,Grasp,Carry
	$(AWDA_RUN_BIN) replay models/golden/metaworld-cpu/episode.awdarec --model models/metaworld-cpu.onnx
	$(AWDA_RUN_BIN) replay models/golden/metaworld-cpu/oracle.awdarec
	@echo "test-e2e: passed in $$(( $$(date +%s) - $$(cat $(CI_OUT)/started) )) s"

demo: setup
	$(CARGO) build --release -p awda-run
	$(PY) -m awda.cli demo $(if $(FAMILY),--family $(FAMILY)) $(if $(TASK),--task $(TASK))

# awda-run first: the run chooses its exported weights by closed-loop episodes (train/select.py).
train: setup
	$(CARGO) build --release -p awda-run
	$(PY) -m awda.cli train --preset cpu --make

# The pick-place family: Sawyer demos (expert only) + Panda targets and TS, then the
# robosuite-cpu preset (resumable: reruns skip existing files and checkpoints).
PP_DATA := $(or $(DATA),data/robosuite)
train-pick-place: setup
	MUJOCO_GL=egl $(PY) -m awda.cli data robosuite --robot panda --split all --preset medium --workers 2 --out $(PP_DATA) || test $$? -eq 1
	MUJOCO_GL=egl $(PY) -m awda.cli data robosuite --robot sawyer --split all --origin expert --preset medium --workers 2 --out $(PP_DATA) || test $$? -eq 1
	$(PY) -m awda.cli train --preset robosuite-cpu --data $(PP_DATA)/panda --demos $(PP_DATA)/sawyer

eval-pick-place: setup
	$(CARGO) build --release -p awda-run
	MUJOCO_GL=egl $(PY) -m awda.cli eval --model $(or $(MODEL),$(error set MODEL=path/to/model.onnx, e.g. the newest of runs/robosuite-cpu/export)) --oracle --tasks pick-place \
	  --episodes $(or $(EPISODES),50) --seed 0 --workers 2 --data $(PP_DATA)/sawyer --out $(or $(OUT),out/eval-pick-place)

eval: setup
	$(CARGO) build --release -p awda-run
	$(PY) -m awda.cli eval --model $(or $(MODEL),models/metaworld-cpu.onnx) --oracle --tasks heldout \
	  --episodes $(or $(EPISODES),20) --seed 0 --workers 2 --data $(or $(DATA),data/metaworld) --out $(or $(OUT),out/eval)

# Each benchmark prints its figures; docs/BENCHMARKS.md records them with the machine.
bench: setup
	$(CARGO) build --release -p awda-run
	$(PY) -m awda.cli data bench --workers 2 --per-task 10
	$(PY) bench/softdtw_bench.py --threads 1
	$(PY) bench/train_throughput.py --preset cpu --threads 1 --steps 3
	$(PY) runtime/cli/bench/make_bench_model.py
	$(or $(CARGO_TARGET_DIR),target)/release/awda-run bench --model out/bench/cpu-random.onnx --threads 1 --python $(PY)
	$(PY) -m awda.eval.bench --episodes 5

# What a robot runs (runtime/README.md, "The deploy build"): no ONNX reader, fat LTO,
# panic = abort, stripped; the model converted once to a tract NNEF archive by the full build.
DEPLOY_DIR := out/deploy
# DEPLOY_FAST=1: tract's graph crates at opt-level 3 (10.4 MB, inference ~1.3x faster)
DEPLOY_FLAGS := $(if $(DEPLOY_FAST),$(foreach p,tract-core tract-data ndarray,--config 'profile.deploy.package.$(p).opt-level=3'))
deploy:
	$(CARGO) build --release -p awda-run
	$(CARGO) build --profile deploy -p awda-run --no-default-features $(DEPLOY_FLAGS)
	mkdir -p $(DEPLOY_DIR)
	$(AWDA_RUN_BIN) convert --model $(or $(MODEL),models/metaworld-cpu.onnx) --out $(DEPLOY_DIR)/model.nnef.tar
	cp $(or $(CARGO_TARGET_DIR),target)/deploy/awda-run $(DEPLOY_DIR)/awda-run
	@echo "deploy: $(DEPLOY_DIR)/awda-run ($$(stat -c %s $(DEPLOY_DIR)/awda-run) bytes) and $(DEPLOY_DIR)/model.nnef.tar"

# Fuzzing, not part of `make test`: the frame decoder under cargo-fuzz (libFuzzer, ASan)
# for FUZZ_SECONDS, then the session fuzzer: FUZZ_MESSAGES random valid messages through
# a real awda-run. cargo-fuzz comes from `cargo install cargo-fuzz`; RUSTC_BOOTSTRAP=1
# lets the stable toolchain take its nightly-only flags.
FUZZ_SECONDS ?= 300
FUZZ_MESSAGES ?= 100000
fuzz:
	@$(CARGO) fuzz --version >/dev/null 2>&1 || { echo "cargo-fuzz missing: cargo install cargo-fuzz"; exit 1; }
	cd fuzz && RUSTC_BOOTSTRAP=1 $(CARGO) fuzz run frame_decoder -- \
	  -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1
	AWDA_SESSION_FUZZ_MESSAGES=$(FUZZ_MESSAGES) $(CARGO) test --release -p awda-run \
	  --test session_fuzz -- --nocapture
