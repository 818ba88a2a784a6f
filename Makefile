# Two commands do everything on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
STAMP  := $(VENV)/.installed
DEVSTAMP := $(VENV)/.installed-dev
MUTSTAMP := $(VENV)/.installed-mutation
ROBOTSTAMP := $(VENV)/.installed-robots

# bash for `pipefail`: a pipeline fails when pip fails, not only when its filter does (below).
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c

# A quiet install: the first screen of `make demo` is the project's output. Two kinds of lines are dropped, nothing
# else; pip's errors, its other warnings and its exit status pass through.
# - "WARNING: Location 'file:///…' is ignored: it is neither a file nor a directory.": a pip configuration
#   (`pip config debug`) that lists local file:// indexes warns once per package they do not hold. It is about the
#   machine, not this project, and a missing local folder is not an error (pip goes on to PyPI).
# - setuptools' "Editable installation." note (a UserWarning that pip relays from the build backend): a reminder
#   that a folder named like a package can shadow it, which is the point of an editable install of this tree.
#   A PYTHONWARNINGS filter on that message alone, added to the user's own.
LOCAL_INDEX_NOTE := ^WARNING: Location 'file://[^']*' is ignored: it is neither a file nor a directory\.$$
QUIET_PIP = { grep -v -E "$(LOCAL_INDEX_NOTE)" >&2 || [ $$? -eq 1 ]; }
EDITABLE_NOTE_OFF = PYTHONWARNINGS="$${PYTHONWARNINGS:+$$PYTHONWARNINGS,}ignore:Editable installation:UserWarning"
comma := ,
# $(call pip_install,ARGS): shows `pip install --quiet ARGS`, then runs it through the filters above (a comma in
# ARGS is written $(comma): a bare one would end the argument)
pip_install = @echo "$(PIP) install --quiet $(1)"; $(EDITABLE_NOTE_OFF) $(PIP) install --quiet $(1) 2>&1 | $(QUIET_PIP)

.PHONY: install dev demo test lint mutation bench train train-family train-general train-rl evaluate clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(call pip_install,--upgrade pip)

# torch's CPU build 2.13.0 is installed first, by exact version, so that the range in pyproject.toml is already
# satisfied and pip never pulls a multi-GB CUDA build.
$(STAMP): pyproject.toml | $(PY)
	$(call pip_install,torch==2.13.0)
	$(call pip_install,-e .)
	touch $@

$(DEVSTAMP): pyproject.toml $(STAMP)
	$(call pip_install,-e '.[dev]')
	touch $@

$(ROBOTSTAMP): pyproject.toml $(STAMP)
	$(call pip_install,-e '.[robots]')
	touch $@

$(MUTSTAMP): pyproject.toml $(DEVSTAMP)
	$(call pip_install,-e '.[dev$(comma)mutation]')
	touch $@

install: $(STAMP)

dev: $(DEVSTAMP)

# Solves the six canonical tasks (variant III) and writes out/postures.png and out/solutions/*.json.
demo: $(STAMP)
	$(VENV)/bin/mol-env demo --out out

# Reproduces the shipped warm-start model (training/pretrained/) from scratch: the per-family network and kNN memory
# (train-family), then the general network that serves every other contact structure (train-general).
# `make train ROBOT=g1` (a catalog name, needs the robots extra): the model of that robot, training/pretrained/g1/,
# from 1800 tasks placed in its dimensions, 3 random starts each (docs/robots-training.md).
#
# train-family, the per-family heads: 2400 tasks solved from 4 random starts each (resumable: rerun after an
# interruption), then the network and the kNN memory (training/pretrained/warmstart.pt, knn.npz).
ROBOT ?= coman
ifeq ($(ROBOT),coman)
train: train-family train-general
TRAIN_DATA ?= data/train
train-family: $(STAMP)
	$(VENV)/bin/mol-env data generate --out $(TRAIN_DATA) --family all --n-tasks 400 --starts 4 --seed 0
	$(VENV)/bin/mol-env train --data $(TRAIN_DATA) --out training/pretrained
else
train: train-family
TRAIN_DATA ?= data/train-$(ROBOT)
train-family: $(ROBOTSTAMP)
	$(VENV)/bin/mol-env data generate --robot $(ROBOT) --out $(TRAIN_DATA) --family all --n-tasks 300 --starts 3 \
		--seed 0
	$(VENV)/bin/mol-env train --robot $(ROBOT) --data $(TRAIN_DATA) --out training/pretrained/$(ROBOT)
endif

# The general warm-starter (training/pretrained/general/, any contact structure; `init="learned"` uses it for the
# structures no family has): 13 600 tasks of the general generator's training split (four seeds), 300 of the six
# families and 210 of the hand-made structures, 2 random starts each (each step resumable), then the per-limb
# network on the four joined, Huber loss (δ 0.5) and trimmed validation (about an hour on 2 cores).
GENERAL_DATA ?= data/general
train-general: $(STAMP)
	$(VENV)/bin/mol-env general data --out $(GENERAL_DATA)/0 --per-family 50 --per-structure 30 --general 1200 \
		--starts 2 --seed 0
	$(VENV)/bin/mol-env general data --out $(GENERAL_DATA)/1 --per-family 0 --per-structure 0 --general 2400 \
		--starts 2 --seed 1
	$(VENV)/bin/mol-env general data --out $(GENERAL_DATA)/2 --per-family 0 --per-structure 0 --general 4000 \
		--starts 2 --seed 2
	$(VENV)/bin/mol-env general data --out $(GENERAL_DATA)/3 --per-family 0 --per-structure 0 --general 6000 \
		--starts 2 --seed 3
	$(VENV)/bin/mol-env general train --data $(GENERAL_DATA)/0 --data $(GENERAL_DATA)/1 --data $(GENERAL_DATA)/2 \
		--data $(GENERAL_DATA)/3 --loss huber --huber-delta 0.5 --validation trimmed --out training/pretrained/general

# The shipped SB3 policy (training/pretrained/rl/): PPO fine-tuning the network (residual action), a fixed step budget.
train-rl: $(STAMP)
	$(VENV)/bin/mol-env train-rl --out training/pretrained/rl --action residual --timesteps 8192 --n-envs 1 --seed 0 \
		--log-std-init -1.5 --n-steps 256 --gap-cost 30

# The README's table: learned / kNN / RL starts against random starts on 2 x 500 unseen tasks.
# `make evaluate ROBOT=g1`: the model of training/pretrained/g1/ on 2 x 300 unseen G1 tasks (no PyBullet hold rates).
ifeq ($(ROBOT),coman)
evaluate: $(STAMP)
	$(VENV)/bin/mol-env evaluate --n-tasks 500 --seed 7 --primal --out out/evaluate_runs \
		--json out/evaluate.json --plots out/evaluate
else
evaluate: $(ROBOTSTAMP)
	$(VENV)/bin/mol-env evaluate --robot $(ROBOT) --n-tasks 300 --seed 7 --verify 0 --out out/evaluate_$(ROBOT)_runs \
		--json out/evaluate_$(ROBOT).json
endif

# The suite on TEST_WORKERS processes (pytest-xdist), each test file on one of them (its module fixtures built once):
# 5 min 12 s against 10 min 19 s on one process, the same 1259 tests, on this 2-core machine (docs/development.md).
TEST_WORKERS ?= 2
test: $(DEVSTAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadfile

# Mutation testing of the core modules (targets and their tests: tests/mutation/targets.toml; scores and the mutants
# judged equivalent: docs/mutation.md). Slow (about an hour on two cores), one worker, lowest priority; not part of
# `make test`. Some targets only: `make mutation TARGETS="encoding checkpoint"`.
TARGETS ?=
mutation: $(MUTSTAMP)
	nice -n 19 $(PY) tests/mutation/run.py $(TARGETS)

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
	$(VENV)/bin/mol-env bench wall --n-tasks 20 --batch 100 --json out/bench_wall.json

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
