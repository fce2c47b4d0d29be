# sb3-sdqn: common tasks. `make help` lists targets and variables; every variable has a `?=` default,
# so a fresh clone needs only `make train ALGO=sdqn`. Training goes through rl-zoo3 (MODEL.md §10).

SHELL := /bin/bash
.DEFAULT_GOAL := help

# --- environment -------------------------------------------------------------------------------
PYTHON ?= python3.11
VENV ?= .venv
PY := $(VENV)/bin/python
VENV_STAMP := $(VENV)/.installed
# Installed before the rest: an unpinned torch resolves to a multi-GB CUDA build.
TORCH_SPEC ?= torch==2.13.0

# --- experiments -------------------------------------------------------------------------------
ENV_ID ?= UAVNoma-v0
ALGOS := $(sort $(basename $(notdir $(wildcard zoo_configs/*.yml))))
ALGO ?= sdqn
LOG_DIR ?= logs
TB_DIR ?= tb
SEED ?= 0
# -1: the YAML's n_timesteps (162000 turns = 300 episodes). With RESUME: the total, not the extra.
N_TIMESTEPS ?= -1
# One evaluation per 10 episodes of 540 turns; the best model is kept as best_model.zip.
EVAL_FREQ ?= 5400
EVAL_EPISODES ?= 5
# One checkpoint (model + replay buffer) per 30 episodes.
SAVE_FREQ ?= 16200
# A checkpoint or model zip to continue from, or `latest` (newest complete checkpoint of ALGO).
RESUME ?=
# The paper's network is tiny (15→70→217, batch 128): CPU, one torch thread (2 threads measured
# ~20× slower on a busy 2-core machine). DEVICE=cuda to try a GPU.
DEVICE ?= cpu
THREADS ?= 1
# Extra rl-zoo3 flags, e.g. ARGS='-params learning_rate:0.01'.
ARGS ?=
# 1: load models with SB3's unpickling `load` (enjoy, RESUME) and read run folders as rl-zoo3 does.
# Only for files you trust: by default nothing in a zip is unpickled (README "Reliability").
UNSAFE_LOAD ?=
# soak: random valid turns over hypothesis-generated configs, every env invariant checked per turn.
SOAK_TURNS ?= 1000000
# sanity: seeds per learner on CartPole-v1 and the masked gridworld; the results JSON.
SANITY_SEEDS ?= 10
SANITY_OUT ?= results/sanity/sanity.json
# enjoy: run id (0 = latest), turns to play (empty: one episode of the run's own config, 180 s × U turns),
# optional GIF.
EXP_ID ?= 0
ENJOY_STEPS ?=
ANIMATION ?=
# tune: several processes or machines given the same STORAGE join one study per ALGO.
STORAGE ?= sqlite:///$(LOG_DIR)/optuna.db
N_TRIALS ?= 10
TUNE_TIMESTEPS ?= 54000
N_EVALUATIONS ?= 5
TUNE_EVAL_EPISODES ?= 3
PYTEST_ARGS ?=
# plot: training curves of ALGO's runs in LOG_DIR (reward) and TB_DIR/ALGO (throughput).
PLOT ?= $(LOG_DIR)/$(ALGO)_training.png
PLOT_WINDOW ?= 10

# Reject an unknown ALGO before anything runs or is written.
ifneq ($(filter train enjoy tune plot,$(MAKECMDGOALS)),)
ifneq ($(words $(ALGO)) $(filter $(ALGO),$(ALGOS)),1 $(strip $(ALGO)))
$(error unknown ALGO '$(ALGO)'; valid ALGOs (zoo_configs/*.yml): $(ALGOS))
endif
endif

ZOO_ARGS = --algo $(ALGO) --env $(ENV_ID) --gym-packages envs --device $(DEVICE) --num-threads $(THREADS) \
	$(if $(filter-out 0,$(UNSAFE_LOAD)),--unsafe-load)

.PHONY: help venv test wheel-test lint format train tensorboard enjoy tune plot bench soak sanity

help: ## list targets and variables
	@echo "Targets:"
	@awk 'BEGIN {FS = ":.*## "} /^[a-z-]+:.*## / {printf "  %-14s %s\n", $$1, $$2}' $(MAKEFILE_LIST)
	@echo "ALGOs: $(ALGOS)"
	@echo "Variables (defaults): ALGO=$(ALGO) SEED=$(SEED) N_TIMESTEPS=$(N_TIMESTEPS) RESUME=<zip|latest>"
	@echo "  EVAL_FREQ=$(EVAL_FREQ) EVAL_EPISODES=$(EVAL_EPISODES) SAVE_FREQ=$(SAVE_FREQ) DEVICE=$(DEVICE)"
	@echo "  LOG_DIR=$(LOG_DIR) TB_DIR=$(TB_DIR) ANIMATION=<out.gif> STORAGE=$(STORAGE) N_TRIALS=$(N_TRIALS)"
	@echo "  ARGS=<extra rl-zoo3 flags> UNSAFE_LOAD=1 (trusted files only) SOAK_TURNS=$(SOAK_TURNS)"

$(VENV_STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install "$(TORCH_SPEC)"
	$(PY) -m pip install -e ".[dev,multiagent,cluster]"
	touch $@

venv: $(VENV_STAMP) ## create .venv and install the package (reinstalls when pyproject.toml changes)

test: $(VENV_STAMP) ## run the test suite (fast tests; slow ones: PYTEST_ARGS='-m slow')
	$(PY) -m pytest $(PYTEST_ARGS)

wheel-test: $(VENV_STAMP) ## build the wheel, install it in a fresh venv (torch CPU first), train outside the repo
	PY=$(PY) PYTHON=$(PYTHON) TORCH_SPEC="$(TORCH_SPEC)" bash .ci/wheel-test

lint: $(VENV_STAMP) ## ruff check + format check
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

format: $(VENV_STAMP) ## ruff format + safe fixes
	$(PY) -m ruff format .
	$(PY) -m ruff check --fix .

train: $(VENV_STAMP) ## train ALGO: model, checkpoints + replay buffer, best model, config in LOG_DIR; TensorBoard in TB_DIR
	$(PY) -m sb3_sdqn.train $(ZOO_ARGS) --conf-file zoo_configs/$(ALGO).yml \
		--log-folder $(LOG_DIR) --tensorboard-log $(TB_DIR)/$(ALGO) --seed $(SEED) --n-timesteps $(N_TIMESTEPS) \
		--eval-freq $(EVAL_FREQ) --eval-episodes $(EVAL_EPISODES) --save-freq $(SAVE_FREQ) --save-replay-buffer \
		--progress $(if $(RESUME),--trained-agent $(RESUME)) $(ARGS)

tensorboard: $(VENV_STAMP) ## serve TensorBoard on TB_DIR
	$(VENV)/bin/tensorboard --logdir $(TB_DIR)

enjoy: $(VENV_STAMP) ## play ALGO's latest run, print its throughput (ANIMATION=out.gif records a GIF)
	$(PY) -m sb3_sdqn.enjoy $(ZOO_ARGS) --folder $(LOG_DIR) --exp-id $(EXP_ID) \
		$(if $(ENJOY_STEPS),--n-timesteps $(ENJOY_STEPS)) --deterministic $(if $(ANIMATION),--animation $(ANIMATION)) \
		$(ARGS)

tune: $(VENV_STAMP) ## Optuna search for ALGO, study "<ALGO>_<ENV_ID>" in STORAGE
	mkdir -p $(LOG_DIR)
	$(PY) -m sb3_sdqn.tune $(ZOO_ARGS) --conf-file zoo_configs/$(ALGO).yml --log-folder $(LOG_DIR) \
		--storage $(STORAGE) --n-trials $(N_TRIALS) --n-timesteps $(TUNE_TIMESTEPS) \
		--n-evaluations $(N_EVALUATIONS) --eval-episodes $(TUNE_EVAL_EPISODES) $(ARGS)

plot: $(VENV_STAMP) ## ALGO's training curves (throughput, reward per episode; runs overlaid) to PLOT
	$(PY) -m sb3_sdqn.plot --algo $(ALGO) --env $(ENV_ID) --log-folder $(LOG_DIR) \
		--tensorboard-log $(TB_DIR)/$(ALGO) --window $(PLOT_WINDOW) --out $(PLOT)

bench: $(VENV_STAMP) ## env and learner speed benchmarks
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_dqn.py

soak: $(VENV_STAMP) ## SOAK_TURNS (10⁶) random valid turns over generated configs, env invariants checked every turn
	$(PY) benchmarks/soak.py --turns $(SOAK_TURNS)

sanity: $(VENV_STAMP) ## MaskedSharedDQN vs SB3 DQN on CartPole-v1, and a masked gridworld's optimum (~40 min)
	$(PY) benchmarks/sanity.py --seeds $(SANITY_SEEDS) --out $(SANITY_OUT)

# --- results report (experiments/, MODEL.md §11–12) -------------------------------------------------
# `make figures`: every run of F1–F6 and T1 (finished runs are skipped: stop and rerun at will; other
# processes or machines sharing RESULTS join in), then docs/figures/* and docs/RESULTS.md.
BUDGET ?= paper
SEEDS ?= 5
F4_SEEDS ?= 3
JOBS ?= 2
RESULTS ?= results
DOCS ?= docs
FIGURES_ARGS ?=
# The smoke never touches RESULTS/DOCS (both are ignored by git under results/).
SMOKE_RESULTS ?= results/smoke
SMOKE_DOCS ?= results/smoke-docs

.PHONY: figures figures-smoke

figures: $(VENV_STAMP) ## results campaign (BUDGET=paper SEEDS=5 F4_SEEDS=3 JOBS=2, resumable) + docs/RESULTS.md
	$(PY) -m experiments $(if $(filter paper smoke,$(BUDGET)),--budget $(BUDGET),--episodes $(BUDGET)) \
		--seeds $(SEEDS) --f4-seeds $(F4_SEEDS) -j $(JOBS) --results $(RESULTS) --docs $(DOCS) $(FIGURES_ARGS)

figures-smoke: $(VENV_STAMP) ## the whole figures pipeline at a tiny budget (< 1 min), then check every output
	rm -rf $(SMOKE_RESULTS) $(SMOKE_DOCS)
	$(PY) -m experiments --budget smoke -j $(JOBS) --results $(SMOKE_RESULTS) --docs $(SMOKE_DOCS)
	$(PY) -m experiments.check $(SMOKE_DOCS)

.PHONY: frame
frame: $(VENV_STAMP) ## render the README's frame of UAVNoma-v0 to docs/frame.png
	$(PY) -m experiments.frame --out docs/frame.png
