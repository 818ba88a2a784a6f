# Two commands do everything on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
STAMP  := $(VENV)/.installed
DEVSTAMP := $(VENV)/.installed-dev
MUTSTAMP := $(VENV)/.installed-mutation

.PHONY: install dev demo test lint mutation bench train train-rl evaluate clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

# torch's CPU build 2.13.0 is installed first, by exact version, so that the range in pyproject.toml is already
# satisfied and pip never pulls a multi-GB CUDA build.
$(STAMP): pyproject.toml | $(PY)
	$(PIP) install --quiet torch==2.13.0
	$(PIP) install --quiet -e .
	touch $@

$(DEVSTAMP): pyproject.toml $(STAMP)
	$(PIP) install --quiet -e '.[dev]'
	touch $@

$(MUTSTAMP): pyproject.toml $(DEVSTAMP)
	$(PIP) install --quiet -e '.[dev,mutation]'
	touch $@

install: $(STAMP)

dev: $(DEVSTAMP)

# Solves the six canonical tasks (variant III) and writes out/postures.png and out/solutions/*.json.
demo: $(STAMP)
	$(VENV)/bin/mol-env demo --out out

# Reproduces the shipped warm-start model (training/pretrained/) from scratch: 2400 tasks solved from 4 random
# starts each (resumable: rerun after an interruption), then the network and the kNN memory.
TRAIN_DATA ?= data/train
train: $(STAMP)
	$(VENV)/bin/mol-env data generate --out $(TRAIN_DATA) --family all --n-tasks 400 --starts 4 --seed 0
	$(VENV)/bin/mol-env train --data $(TRAIN_DATA) --out training/pretrained

# The shipped SB3 baseline (training/pretrained/rl/): PPO with behaviour cloning, a fixed step budget.
train-rl: $(STAMP)
	$(VENV)/bin/mol-env train-rl --out training/pretrained/rl --timesteps 16384 --n-envs 2 --seed 0 --bc

# The README's table: learned / kNN / RL starts against random starts on 2 x 500 unseen tasks.
evaluate: $(STAMP)
	$(VENV)/bin/mol-env evaluate --n-tasks 500 --seed 7 --primal --out out/evaluate_runs \
		--json out/evaluate.json --plots out/evaluate

test: $(DEVSTAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest

# Mutation testing of the core modules (targets and their tests: tools/mutation.toml; scores and the mutants
# judged equivalent: docs/mutation.md). Slow (about an hour on two cores), one worker, lowest priority; not part of
# `make test`. Some targets only: `make mutation TARGETS="encoding checkpoint"`.
TARGETS ?=
mutation: $(MUTSTAMP)
	nice -n 19 $(PY) tools/mutation.py $(TARGETS)

lint: $(DEVSTAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

bench: $(STAMP)
	$(VENV)/bin/mol-env bench solve --variant II --trials 50 --json out/bench_II.json
	$(VENV)/bin/mol-env bench solve --variant III --trials 50 --json out/bench_III.json
	$(VENV)/bin/mol-env bench warm --variant II --trials 50 --json out/bench_warm_II.json
	$(VENV)/bin/mol-env bench warm --variant III --trials 50 --json out/bench_warm_III.json
	$(VENV)/bin/mol-env bench verify --json out/bench_verify.json
	$(VENV)/bin/mol-env bench families --n-tasks 100 --json out/bench_families.json
	$(VENV)/bin/mol-env bench env --json out/bench_env.json

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
