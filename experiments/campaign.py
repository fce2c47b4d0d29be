"""The results campaign: every run behind the figures F1–F6 and the claims table T1 (MODEL.md §11, §12).

``python -m experiments.campaign --budget paper --seeds 5 -j 2`` trains and evaluates every run of
:data:`RUNS` that is not finished yet. A run is one (figure, variant, seed) and lives in
``<results>/<figure>/<variant>/seed<k>/``:

==================  ==========================================================================
``spec.json``       what the run is (algorithm, overrides, budget, the exact train command)
``logs/``           rl-zoo3's log folder: checkpoints, final model, ``config.yml`` (not committed)
``worker.log``      the run's output (training progress, evaluation)
``eval_curve.csv``  evaluation throughput per checkpoint: episode, mean, one column per eval seed
``trace.csv``       R(t) of the final model on every evaluation episode (F3)
``trajectory_ep<E>.csv``  positions in the first evaluation episode with the episode-E model (F2)
``outage.csv``      F6 only: worst-user outage per (access, ρ, cluster size, draw)
``meta.json``       spec + wall times + versions
``DONE``            completion marker, written last (atomically): a run with it is skipped
``LOCK``            claim of a running run (``os.open(O_CREAT | O_EXCL)``): other processes skip it
==================  ==========================================================================

Training goes through ``sb3_sdqn.train.main`` (what ``make train`` / ``python -m sb3_sdqn.train`` run)
with rl-zoo3's own flags (``spec.json`` holds the equivalent command line); evaluation is
:mod:`experiments.evaluation` on the saved checkpoints. There is no second training loop.
``python -m experiments.campaign --worker <run folder>`` redoes one run by hand.

Runs that several figures share (SDQN with the paper's settings is the NOMA curve of F1, the
re-clustering curve of F3, the SDQN-3D curve of F5, the (3, 6) / 10 m/s / 29 dBm point of F4 and the
model of F2) are trained once, under the figure listed in :data:`RUNS`; :data:`FIGURE_RUNS` says which
runs each figure reads. Identical configurations trained twice would differ only by noise.

Concurrency: ``-j N`` keeps N worker processes busy (one torch thread each); several campaign processes
(or machines sharing the folder) may run at the same time: each run is claimed with an exclusive lock
file, so no run is done twice. A lock left by a killed campaign on this host (its pid is gone) is broken
automatically; one from another host needs ``--force``. Ctrl-C or SIGTERM stops the workers and frees
their runs; an unfinished run restarts from scratch next time (a paper-budget run is minutes long).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import platform
import signal
import socket
import sys
import time
import traceback
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "UAVNoma-v0"
LOCK, DONE, FAILED, SPEC, META = "LOCK", "DONE", "FAILED", "spec.json", "meta.json"
CAMPAIGN_LOG = "campaign_log.jsonl"
PROGRESS_REFRESH_S = 10.0
"""The campaign's progress bar (stderr) is redrawn at least this often."""
FINAL_FRACTION = 5 / 6
"""Evaluation points after this fraction of the budget are the "final" ones (ε = 0 from 250/300 on)."""
F2_FRACTIONS = (1 / 3, 5 / 6)
"""F2's checkpoints: episodes 100 and 250 of 300 (paper §V), scaled to the budget."""
DIAGNOSTIC_SEEDS = 3
"""Seeds of a D1 diagnostic run: enough for a CI; they explain a result, they are not a claim."""
DQN_FAMILY = ("sdqn", "mutual", "sdqn2d", "sdqn_nomask", "sdqn_oma", "sdqn_norecluster", "dqn", "sdqn_plus")


# ---------------------------------------------------------------------- the run table
@dataclass(frozen=True)
class RunSpec:
    """One variant of one figure; :meth:`runs` expands it over seeds.

    :param figure: folder under the results root (the figure that owns the run).
    :param variant: folder name of the variant.
    :param label: legend text.
    :param kind: ``"train"`` (a zoo ALGO), ``"scripted"`` (evaluation only) or ``"outage"`` (F6 simulation).
    :param algo: zoo ALGO (``zoo_configs/<algo>.yml``) or scripted policy name.
    :param params: hyperparameter overrides (rl-zoo3 ``-params``), the paper's own variations only.
    :param env_kwargs: config overrides merged over the YAML's ``env_kwargs``.
    :param seeds: ``"main"`` (``--seeds``), ``"f4"`` (``--f4-seeds``), ``"diagnostic"`` (``--seeds``, at
        most :data:`DIAGNOSTIC_SEEDS`) or ``"one"`` (deterministic policy).
    :param eval_points: ``"all"`` checkpoints (a training curve) or ``"final"`` ones only (F4).
    :param record_f2: also record F2's trajectories.
    :param smoke: part of ``--budget smoke`` (all but most of F4's grid: the smoke covers every code path).
    """

    figure: str
    variant: str
    label: str
    kind: str
    algo: str
    params: Mapping[str, Any] = field(default_factory=dict)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    seeds: str = "main"
    eval_points: str = "all"
    record_f2: bool = False
    smoke: bool = True

    @property
    def key(self) -> str:
        return f"{self.figure}/{self.variant}"


F4_SCENARIOS = ((3, 6), (4, 10))
F4_SPEEDS_MPS = (2.0, 5.0, 10.0, 20.0)
F4_POWERS_DBM = (23.0, 29.0)
F4_SMOKE_SPEEDS_MPS = (5.0, 10.0)
DEFAULT_SCENARIO = {"n_uavs": 3, "n_users": 6, "max_user_speed_mps": 10.0, "max_tx_power_dbm": 29.0}


F4_POLICIES = ("sdqn", "greedy")
"""F4 trains SDQN per point; the greedy reference (beyond the paper, as in F5) shows what the point allows."""
F4_DEFAULT_KEYS = {"sdqn": "F1/sdqn", "greedy": "F5/greedy"}
"""The runs that stand for F4's default point (U, K, V_max, P_max) = (3, 6, 10 m/s, 29 dBm)."""


def f4_variant(n_uavs: int, n_users: int, speed_mps: float, power_dbm: float, policy: str = "sdqn") -> str:
    return f"{policy}_U{n_uavs}K{n_users}_v{speed_mps:g}_p{power_dbm:g}"


def f4_point(n_uavs: int, n_users: int, speed_mps: float, power_dbm: float) -> dict[str, Any]:
    """One F4 point as config overrides (U, K, V_max in m/s, P_max in dBm)."""
    return {
        "n_uavs": n_uavs,
        "n_users": n_users,
        "max_user_speed_mps": speed_mps,
        "max_tx_power_dbm": power_dbm,
    }


def f4_key(n_uavs: int, n_users: int, speed_mps: float, power_dbm: float, policy: str = "sdqn") -> str:
    """The run behind one F4 point: its own ``F4/`` run, or F1's / F5's at the default point."""
    if f4_point(n_uavs, n_users, speed_mps, power_dbm) == DEFAULT_SCENARIO:
        return F4_DEFAULT_KEYS[policy]
    return f"F4/{f4_variant(n_uavs, n_users, speed_mps, power_dbm, policy)}"


def _f4_spec(n_uavs: int, n_users: int, speed: float, power: float, policy: str) -> RunSpec:
    point = f4_point(n_uavs, n_users, speed, power)
    label = f"U={n_uavs}, K={n_users}, V_max={speed:g} m/s, P_max={power:g} dBm"
    smoke = speed in F4_SMOKE_SPEEDS_MPS
    variant = f4_variant(n_uavs, n_users, speed, power, policy)
    if policy == "greedy":
        return RunSpec(
            "F4",
            variant,
            f"greedy, {label}",
            "scripted",
            "greedy",
            env_kwargs=point,
            seeds="one",
            smoke=smoke,
        )
    return RunSpec(
        "F4", variant, label, "train", "sdqn", env_kwargs=point, seeds="f4", eval_points="final", smoke=smoke
    )


def _f4_specs() -> list[RunSpec]:
    return [
        _f4_spec(n_uavs, n_users, speed, power, policy)
        for policy in F4_POLICIES
        for n_uavs, n_users in F4_SCENARIOS
        for speed in F4_SPEEDS_MPS
        for power in F4_POWERS_DBM
        if f4_point(n_uavs, n_users, speed, power) != DEFAULT_SCENARIO  # F1's / F5's runs stand there
    ]


LR_HIGH = {"learning_rate": 0.01}  # the paper's second learning rate (F1)
PAPER_CHANNEL = {"channel": "paper"}  # MODEL.md §4: the sensitivity row
USER_OFFSETS = {"observe_user_offsets": True}  # eq. 22 plus where the acting UAV's users are
NO_FADING = {"fading": False}  # the mean channel: one turn's reward without Rayleigh noise
ONE_MAP = {"map_seed": 7}  # one street map and debris for every env (destinations still redrawn)
BANDIT = {"gamma": 0.0}  # the one-step problem: greedy's own objective
LADDER: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    # rung: (what it adds, hyperparameter overrides, env overrides), easiest first (MODEL.md §14)
    "L0": ("γ = 0, no fading, one map", BANDIT, {**NO_FADING, **ONE_MAP}),
    "L1": ("+ fading", BANDIT, ONE_MAP),
    "L2": ("+ γ > 0", {}, ONE_MAP),
    "L3": ("+ unseen maps (the default scenario)", {}, {}),
}
"""The learning ladder of SDQN+: each rung adds one difficulty to the one below."""
SDQN_PLUS_HEAD = {"net_arch": [128, 128], "action_blocks": [[7, 1], [7, 3], [7, 9], [7, 9], [7, 9]]}
SDQN_PLUS_ABLATIONS: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    # variant: (ingredient removed, hyperparameter overrides, env overrides); zoo_configs/sdqn_plus.yml
    "no_shaping": ("the action-mean shaping", {}, {"reward_shaping": "none"}),
    "no_own_turn": ("own-turn bootstrapping", {"bootstrap": "next_turn"}, {}),
    "no_branching": ("action branching", {"policy_kwargs": {**SDQN_PLUS_HEAD, "dueling": True}}, {}),
    "no_dueling": ("the dueling head", {"policy_kwargs": {**SDQN_PLUS_HEAD, "branching": True}}, {}),
    "no_user_offsets": ("users' offsets in the state", {}, {"observe_user_offsets": False}),
}
SDQN_PLUS_CANDIDATES: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    # variant: (what replaces an ingredient, hyperparameter overrides, env overrides)
    "mean_rate": (
        "mean-rate potential (Φ = the mean-channel reward / (1 − γ)) instead of the action mean",
        {},
        {"reward_shaping": "mean_rate", "shaping_scale": 50.0},
    ),
}
"""SDQN+ with one ingredient replaced by a candidate chosen on validation episodes (MODEL.md §14)."""
"""One ingredient of SDQN+ removed at a time (the ablation table of docs/RESULTS.md)."""


def _ladder_specs() -> list[RunSpec]:
    specs = []
    for rung, (adds, params, env_kwargs) in LADDER.items():
        if not params and not env_kwargs:  # the default scenario: F7/sdqn_plus itself
            continue
        specs.append(
            RunSpec(
                "L",
                f"sdqn_plus_{rung}",
                f"SDQN+, {rung}: {adds}",
                "train",
                "sdqn_plus",
                params=params,
                env_kwargs=env_kwargs,
                seeds="diagnostic",
                smoke=False,
            )
        )
    for name, env_kwargs in (
        ("greedy_one_map_no_fading", {**NO_FADING, **ONE_MAP}),
        ("greedy_one_map", ONE_MAP),
    ):
        specs.append(
            RunSpec(
                "L",
                name,
                name.replace("_", " "),
                "scripted",
                "greedy",
                env_kwargs=env_kwargs,
                seeds="one",
                smoke=False,
            )
        )
    return specs


def _f7_specs() -> list[RunSpec]:
    specs = [RunSpec("F7", "sdqn_plus", "SDQN+", "train", "sdqn_plus")]
    for name, (replaced, params, env_kwargs) in SDQN_PLUS_CANDIDATES.items():
        specs.append(
            RunSpec(
                "F7",
                f"sdqn_plus_{name}",
                f"SDQN+ with {replaced}",
                "train",
                "sdqn_plus",
                params=params,
                env_kwargs=env_kwargs,
                smoke=False,
            )
        )
    for name, (removed, params, env_kwargs) in SDQN_PLUS_ABLATIONS.items():
        specs.append(
            RunSpec(
                "F7",
                f"sdqn_plus_{name}",
                f"SDQN+ without {removed}",
                "train",
                "sdqn_plus",
                params=params,
                env_kwargs=env_kwargs,
                smoke=False,
            )
        )
    return specs


RUNS: tuple[RunSpec, ...] = (
    RunSpec("F1", "sdqn", "SDQN-3D (NOMA, lr 1e-3)", "train", "sdqn", record_f2=True),
    RunSpec("F1", "sdqn_oma", "OMA, lr 1e-3", "train", "sdqn_oma"),
    RunSpec("F1", "sdqn_lr0.01", "NOMA, lr 1e-2", "train", "sdqn", params=LR_HIGH),
    RunSpec("F1", "sdqn_oma_lr0.01", "OMA, lr 1e-2", "train", "sdqn_oma", params=LR_HIGH),
    RunSpec("F3", "sdqn_norecluster", "SDQN, no re-clustering", "train", "sdqn_norecluster"),
    RunSpec("F3", "mutual", "mutual learning (equal clusters)", "train", "mutual"),
    RunSpec("F5", "dqn", "independent DQN", "train", "dqn"),
    RunSpec("F5", "sdqn2d", "SDQN-2D", "train", "sdqn2d"),
    RunSpec("F5", "sdqn_nomask", "SDQN-3D, no mask", "train", "sdqn_nomask"),
    RunSpec("F5", "maskppo", "MaskablePPO", "train", "maskppo"),
    RunSpec("F5", "circular", "circular", "scripted", "circular", seeds="one"),
    RunSpec("F5", "greedy", "greedy (model-based reference)", "scripted", "greedy", seeds="one"),
    RunSpec("F5", "random", "random valid actions", "scripted", "random"),
    RunSpec("T1", "sdqn_channel_paper", "NOMA, channel='paper'", "train", "sdqn", env_kwargs=PAPER_CHANNEL),
    RunSpec(
        "T1", "sdqn_oma_channel_paper", "OMA, channel='paper'", "train", "sdqn_oma", env_kwargs=PAPER_CHANNEL
    ),
    RunSpec("F6", "outage", "worst-user outage", "outage", "outage", seeds="one"),
    *_f4_specs(),
    # D1, beyond the paper: the likely reasons SDQN loses, tested (docs/RESULTS.md, "Where SDQN loses").
    RunSpec(
        "D1",
        "sdqn_user_offsets",
        "SDQN-3D, users' offsets in the state",
        "train",
        "sdqn",
        env_kwargs=USER_OFFSETS,
        seeds="diagnostic",
    ),
    RunSpec(
        "D1",
        "sdqn_no_fading",
        "SDQN-3D, no fading",
        "train",
        "sdqn",
        env_kwargs=NO_FADING,
        seeds="diagnostic",
    ),
    RunSpec(  # the easiest case, greedy's own problem: one-step reward (γ = 0), mean channel, users located
        "D1",
        "sdqn_bandit",
        "SDQN-3D, γ = 0, no fading, users' offsets",
        "train",
        "sdqn",
        params={"gamma": 0.0},
        env_kwargs={**NO_FADING, **USER_OFFSETS},
        seeds="diagnostic",
    ),
    RunSpec(
        "D1", "greedy_no_fading", "greedy, no fading", "scripted", "greedy", env_kwargs=NO_FADING, seeds="one"
    ),
    # Beyond the paper: SDQN+, its ladder and its ablations (docs/RESULTS.md, "What makes SDQN learn").
    *_ladder_specs(),
    *_f7_specs(),
)
SPECS: dict[str, RunSpec] = {spec.key: spec for spec in RUNS}

FIGURE_RUNS: dict[str, tuple[str, ...]] = {
    "F1": ("F1/sdqn", "F1/sdqn_oma", "F1/sdqn_lr0.01", "F1/sdqn_oma_lr0.01"),
    "F2": ("F1/sdqn",),
    "F3": ("F1/sdqn", "F3/sdqn_norecluster", "F3/mutual"),
    "F4": ("F1/sdqn", "F5/greedy", *(s.key for s in RUNS if s.figure == "F4")),
    "F5": (
        "F5/circular",
        "F5/dqn",
        "F5/sdqn2d",
        "F3/mutual",
        "F5/sdqn_nomask",
        "F1/sdqn",
        "F5/maskppo",
        "F5/greedy",
        "F5/random",
    ),
    "F6": ("F6/outage",),
    "D1": ("F1/sdqn", "D1/sdqn_user_offsets", "D1/sdqn_no_fading", "D1/greedy_no_fading", "D1/sdqn_bandit"),
    "L": (*(s.key for s in RUNS if s.figure == "L"), "F7/sdqn_plus", "F5/greedy"),
    "F7": (
        *(s.key for s in RUNS if s.figure == "F7"),
        "F1/sdqn",
        "F5/maskppo",
        "F5/greedy",
        "F5/circular",
        "F5/random",
    ),
    "T1": (
        "F1/sdqn",
        "F1/sdqn_oma",
        "F1/sdqn_lr0.01",
        "F1/sdqn_oma_lr0.01",
        "F3/sdqn_norecluster",
        "F3/mutual",
        "F5/dqn",
        "T1/sdqn_channel_paper",
        "T1/sdqn_oma_channel_paper",
        "F6/outage",
    ),
}
"""The runs each figure reads (the table T1 and the diagnostic D1 included)."""
FIGURES = tuple(FIGURE_RUNS)


# ---------------------------------------------------------------------- budgets
@dataclass(frozen=True)
class Budget:
    """How long every run trains and how it is evaluated; one budget for the whole campaign.

    :param name: ``paper``, ``smoke`` or ``episodes<N>``.
    :param episodes: training episodes per run (paper: 300).
    :param eval_every: episodes between evaluation checkpoints (paper: 10).
    :param n_eval_episodes: evaluation episodes per checkpoint (MODEL.md §12: 20).
    :param env_kwargs: config overrides of the budget itself (smoke: a 10 s service).
    :param params: hyperparameter overrides per ALGO family (smoke only: so that learning starts at all).
    :param outage_draws: F6 Monte-Carlo draws (geometries).
    :param outage_fading: fading realizations per draw (F6).
    :param smoke_only: restrict the campaign to the runs marked ``smoke``.
    :param eval_set: the episodes every checkpoint plays: ``"evaluation"`` (the reported results,
        MODEL.md §12) or ``"validation"`` (choosing ingredients and hyperparameters: never the
        evaluation episodes), :data:`experiments.evaluation.EVAL_SETS`.
    """

    name: str
    episodes: int
    eval_every: int
    n_eval_episodes: int = 20
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    outage_draws: int = 1000
    outage_fading: int = 1000
    smoke_only: bool = False
    eval_set: str = "evaluation"

    def as_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(dataclasses.asdict(self)))


PAPER = Budget("paper", episodes=300, eval_every=10)
SMOKE = Budget(
    "smoke",
    episodes=2,
    eval_every=1,
    n_eval_episodes=2,
    env_kwargs={"duration_s": 10.0},  # 10 time steps: 30 turns per episode with U = 3
    params={
        # plumbing only: the paper's learning_starts (10 000 turns) is never reached in 60 turns
        **{key: {"learning_starts": 20, "batch_size": 16} for key in DQN_FAMILY},
        "maskppo": {"n_steps": 30, "batch_size": 30, "n_epochs": 1},
    },
    outage_draws=40,
    outage_fading=100,
    smoke_only=True,
)


def budget_for(name: str | None, episodes: int | None, eval_set: str = "evaluation") -> Budget:
    """``--budget paper|smoke``, or ``--episodes N``: the paper's settings, N episodes, ~30 evaluations.

    ``eval_set="validation"``: the same budget evaluated on the validation episodes (for choosing
    ingredients), named ``<budget>-validation`` so its results never mix with the reported ones.
    """
    from experiments.evaluation import EVAL_SETS

    if eval_set not in EVAL_SETS:
        raise ValueError(f"eval_set={eval_set!r} is invalid: expected one of {sorted(EVAL_SETS)}")
    budget = _named_budget(name, episodes)
    if eval_set == "evaluation":
        return budget
    return dataclasses.replace(budget, name=f"{budget.name}-{eval_set}", eval_set=eval_set)


def _named_budget(name: str | None, episodes: int | None) -> Budget:
    if episodes is not None:
        if episodes < 1:
            raise ValueError(f"episodes={episodes!r} is invalid: expected an integer ≥ 1")
        if name not in (None, "paper"):
            raise ValueError(f"--episodes goes with --budget paper (got --budget {name})")
        if episodes == PAPER.episodes:
            return PAPER
        return dataclasses.replace(
            PAPER, name=f"episodes{episodes}", episodes=episodes, eval_every=max(1, episodes // 30)
        )
    budgets = {"paper": PAPER, "smoke": SMOKE}
    if (name or "paper") not in budgets:
        raise ValueError(f"budget={name!r} is invalid: expected one of {sorted(budgets)}")
    return budgets[name or "paper"]


# ---------------------------------------------------------------------- one run
@dataclass(frozen=True)
class Run:
    spec: RunSpec
    seed: int

    def folder(self, results: Path) -> Path:
        return results / self.spec.figure / self.spec.variant / f"seed{self.seed}"

    @property
    def name(self) -> str:
        return f"{self.spec.key}/seed{self.seed}"


def seeds_of(spec: RunSpec, n_seeds: int, n_f4_seeds: int) -> range:
    diagnostic = range(min(n_seeds, DIAGNOSTIC_SEEDS))
    return {"main": range(n_seeds), "f4": range(n_f4_seeds), "diagnostic": diagnostic, "one": range(1)}[
        spec.seeds
    ]


def select_runs(
    figures: Iterable[str] | None,
    budget: Budget,
    n_seeds: int,
    n_f4_seeds: int,
    variants: Iterable[str] | None = None,
) -> list[Run]:
    """The runs the given figures need (all figures: ``None``), optionally only some ``variants``.

    Seed-major order (every variant's seed 0, then every seed 1, ...): a campaign stopped part-way
    leaves every variant with about the same number of seeds, so the claims can already be compared.
    """
    figures = list(FIGURES if figures is None else figures)
    unknown = [f for f in figures if f not in FIGURE_RUNS]
    if unknown:
        raise ValueError(f"figures {unknown} are invalid: expected some of {list(FIGURES)}")
    keys = {key for f in figures for key in FIGURE_RUNS[f]}
    specs = [s for s in RUNS if s.key in keys and (s.smoke or not budget.smoke_only)]
    if variants is not None:
        wanted = set(variants)
        unknown = wanted - {s.variant for s in RUNS}
        if unknown:
            raise ValueError(
                f"variants {sorted(unknown)} are invalid: expected some of {[s.variant for s in RUNS]}"
            )
        specs = [s for s in specs if s.variant in wanted]
    runs = [Run(spec, seed) for spec in specs for seed in seeds_of(spec, n_seeds, n_f4_seeds)]
    return sorted(runs, key=lambda run: run.seed)  # stable: table order within a seed


def zoo_env_kwargs(algo: str) -> dict[str, Any]:
    """The ``env_kwargs`` of ``zoo_configs/<algo>.yml`` (its ``base`` resolved, as training reads it)."""
    from sb3_sdqn.zoo import config_path, read_config

    return dict(read_config(config_path(algo), ENV_ID).get("env_kwargs") or {})


def run_env_kwargs(spec: RunSpec, budget: Budget) -> dict[str, Any]:
    """The env of a run: YAML ``env_kwargs`` < budget < the variant's overrides.

    Merged by ``sb3_sdqn.zoo.merge_env_kwargs``, the function training itself merges with, so this is
    the env the run trains on (``_check_trained_env`` compares them after training).
    """
    from sb3_sdqn.zoo import merge_env_kwargs

    base = zoo_env_kwargs(spec.algo) if spec.kind == "train" else {}
    return merge_env_kwargs(base, budget.env_kwargs, spec.env_kwargs)


def turns_per_episode(env_kwargs: Mapping[str, Any]) -> int:
    """T/Δt time steps × U turns (MODEL.md §2)."""
    from envs.uav_noma.config import ScenarioConfig

    cfg = ScenarioConfig.from_mapping(env_kwargs)
    return cfg.n_steps * cfg.n_uavs


def train_kwargs(run: Run, budget: Budget, log_folder: Path) -> dict[str, Any]:
    """The keyword arguments of ``sb3_sdqn.train.run`` for ``run`` (stored in ``spec.json`` as ``train``).

    Dicts, not ``key:repr`` strings: the worker passes them to ``run`` as they are. The env overrides are
    the budget's and the variant's; ``run`` merges them over the YAML's ``env_kwargs`` key by key.
    """
    from sb3_sdqn.zoo import merge_env_kwargs

    spec = run.spec
    turns = turns_per_episode(run_env_kwargs(spec, budget))
    return {
        "algo": spec.algo, "env_id": ENV_ID, "gym_packages": ["envs"],
        "conf_file": str(Path("zoo_configs") / f"{spec.algo}.yml"),
        "log_folder": str(log_folder), "seed": run.seed,
        "n_timesteps": budget.episodes * turns,
        "extra_args": [
            "--eval-freq", "-1",  # evaluation follows, on the fixed evaluation seeds (MODEL.md §12)
            "--save-freq", str(budget.eval_every * turns),
            "--device", "cpu", "--num-threads", "1",
        ],
        "env_kwargs": merge_env_kwargs(budget.env_kwargs, spec.env_kwargs),
        "hyperparams": {**budget.params.get(spec.algo, {}), **spec.params},
    }  # fmt: skip


def train_argv(run: Run, budget: Budget, log_folder: Path) -> list[str]:
    """The ``python -m sb3_sdqn.train`` arguments equivalent to :func:`train_kwargs` (in ``spec.json``)."""
    from sb3_sdqn.train import RunConfig

    return RunConfig(**train_kwargs(run, budget, log_folder)).argv()


def make_spec_json(run: Run, budget: Budget, results: Path) -> dict[str, Any]:
    folder = run.folder(results)
    spec = run.spec
    env_kwargs = run_env_kwargs(spec, budget)
    data: dict[str, Any] = {
        "figure": spec.figure,
        "variant": spec.variant,
        "label": spec.label,
        "kind": spec.kind,
        "algo": spec.algo,
        "seed": run.seed,
        "params": dict(spec.params),
        "env_kwargs": env_kwargs,
        "eval_points": spec.eval_points,
        "record_f2": spec.record_f2,
        "budget": budget.as_dict(),
        "turns_per_episode": turns_per_episode(env_kwargs),
    }
    if spec.kind == "train":
        data["train"] = train_kwargs(run, budget, folder / "logs")  # what the worker runs
        data["train_argv"] = train_argv(run, budget, folder / "logs")  # the same, as a command line
        data["train_command"] = train_command(data["train_argv"])
    return data


def train_command(argv: Sequence[str]) -> str:
    """The shell line that runs ``python -m sb3_sdqn.train`` with ``argv``."""
    return "python -m sb3_sdqn.train " + " ".join(_quote(a) for a in argv)


def _quote(arg: str) -> str:
    """Shell quoting that keeps rl-zoo3's ``key:'string'`` readable (``"access:'oma'"``)."""
    import shlex

    if "'" in arg and not any(c in arg for c in '"$`\\!'):
        return f'"{arg}"'
    return shlex.quote(arg)


# ---------------------------------------------------------------------- locks and markers
def _write_atomic(path: Path, text: str) -> None:
    from sb3_sdqn.callbacks import atomic_save  # temp file, fsync, os.replace

    atomic_save(path, lambda file: file.write(text.encode()))


def is_done(folder: Path) -> bool:
    return (folder / DONE).is_file()


def _lock_is_stale(lock: Path) -> bool:
    """A lock of this host whose process is gone (or an unreadable lock older than a minute)."""
    try:
        info = json.loads(lock.read_text())
        host, pid = info["host"], int(info["pid"])
    except FileNotFoundError:
        return True
    except (ValueError, KeyError, TypeError):
        with contextlib.suppress(FileNotFoundError):
            return time.time() - lock.stat().st_mtime > 60
        return True
    if host != socket.gethostname():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def claim(folder: Path, force: bool = False) -> bool:
    """Claim the run in ``folder``: True if this process now owns it (and must :func:`release` it).

    False if it is done, or locked by a live process (or, without ``force``, by another host).
    The lock file is created with ``O_CREAT | O_EXCL``: of several claimers exactly one wins.
    """
    folder.mkdir(parents=True, exist_ok=True)
    if is_done(folder):
        return False
    lock = folder / LOCK
    for attempt in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            if attempt == 0 and (force or _lock_is_stale(lock)):
                with contextlib.suppress(FileNotFoundError):
                    lock.unlink()
                continue
            return False
        with os.fdopen(fd, "w") as file:
            json.dump({"host": socket.gethostname(), "pid": os.getpid(), "time": time.time()}, file)
        if is_done(folder):  # finished by another process between the check and the claim
            release(folder)
            return False
        return True
    return False


def release(folder: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        (folder / LOCK).unlink()


def mark_done(folder: Path, meta: Mapping[str, Any]) -> None:
    """Write ``meta.json``, then the ``DONE`` marker last (both atomically)."""
    _write_atomic(folder / META, json.dumps(meta, indent=2, default=str))
    _write_atomic(folder / DONE, f"{time.strftime('%Y-%m-%dT%H:%M:%S')}\n")


# ---------------------------------------------------------------------- the worker (one run, own process)
def _checkpoints(log_folder: Path, algo: str, turns: int, episodes: int) -> dict[float, Path]:
    """Training episode → model zip: every checkpoint, plus the final model if no checkpoint has its step."""
    import re

    runs = sorted(log_folder.glob(f"{algo}/{ENV_ID}_*"))
    if len(runs) != 1:
        raise RuntimeError(f"expected one rl-zoo3 run folder under {log_folder}/{algo}, found {runs}")
    run = runs[0]
    pattern = re.compile(r"rl_model_(\d+)_steps\.zip")
    points = {int(m.group(1)) / turns: p for p in run.iterdir() if (m := pattern.fullmatch(p.name))}
    final = run / f"{ENV_ID}.zip"
    if not final.is_file():
        raise RuntimeError(f"{final} missing: training did not finish")
    last = max(points, default=0.0)
    if last < episodes:  # the budget is not a multiple of the checkpoint interval
        points[float(episodes)] = final
    return dict(sorted(points.items()))


def _check_trained_env(log_folder: Path, algo: str, env_kwargs: Mapping[str, Any]) -> None:
    """The env rl-zoo3 trained on (its saved ``config.yml``) must be the one the evaluation builds."""
    (config,) = log_folder.glob(f"{algo}/{ENV_ID}_*/{ENV_ID}/config.yml")
    from sb3_sdqn.cli_checks import read_run_yaml  # no object construction: the folder may be shared

    saved = dict(read_run_yaml(config))  # rl-zoo3 writes an OrderedDict
    trained = dict(saved.get("env_kwargs") or {})
    if trained != dict(env_kwargs):
        raise RuntimeError(
            f"{config}: trained env_kwargs {trained} differ from the evaluated {dict(env_kwargs)}"
        )


def _write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    import csv

    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(header)
        writer.writerows(rows)
    os.replace(tmp, path)


def _select_eval_points(
    points: Mapping[float, Path], episodes: int, which: str
) -> tuple[list[float], list[float]]:
    """Episodes to evaluate (all, or the final sixth), and F2's: the nearest to 1/3 and 5/6 of the budget."""
    available = sorted(points)
    f2 = sorted({min(available, key=lambda e, f=f: (abs(e - f * episodes), e)) for f in F2_FRACTIONS})
    if which == "final":
        return [e for e in available if e > FINAL_FRACTION * episodes + 1e-9] or available[-1:], f2
    return available, f2


def _eval_seeds(budget: Mapping[str, Any]) -> tuple[int, ...]:
    """The episode seeds of a budget (``spec.json``'s ``budget``): its ``eval_set``."""
    from experiments.evaluation import EVAL_SETS

    return EVAL_SETS[budget.get("eval_set", "evaluation")]


def _eval_header(n: int, seeds: Sequence[int]) -> list[str]:
    return [f"seed{s}" for s in seeds[:n]]


def _write_trace(folder: Path, result: Any, step_s: float, seeds: Sequence[int]) -> None:
    n_episodes, n_steps = result.sum_rate_kbps.shape
    rows = [[round(t * step_s, 6), *result.sum_rate_kbps[:, t]] for t in range(n_steps)]
    _write_csv(folder / "trace.csv", ["t_s", *_eval_header(n_episodes, seeds)], rows)


def _write_trajectory(folder: Path, episode: float, result: Any) -> None:
    header = ["t_s", "kind", "index", "x_m", "y_m", "z_m", "serving"]
    _write_csv(folder / f"trajectory_ep{episode:g}.csv", header, result.trajectory)


def _evaluate_trained(folder: Path, spec: dict[str, Any]) -> dict[str, Any]:
    from envs.uav_noma.config import ScenarioConfig
    from experiments.evaluation import evaluate, load_model

    budget = spec["budget"]
    log_folder = folder / "logs"
    _check_trained_env(log_folder, spec["algo"], spec["env_kwargs"])
    points = _checkpoints(log_folder, spec["algo"], spec["turns_per_episode"], budget["episodes"])
    chosen, f2_episodes = _select_eval_points(points, budget["episodes"], spec["eval_points"])
    f2_episodes = f2_episodes if spec["record_f2"] else []
    n_episodes, step_s = budget["n_eval_episodes"], ScenarioConfig.from_mapping(spec["env_kwargs"]).step_s
    seeds = _eval_seeds(budget)
    rows = []
    for episode in sorted(set(chosen) | set(f2_episodes)):
        record = episode in f2_episodes
        model = load_model(points[episode], spec["algo"])
        result = evaluate(model, spec["env_kwargs"], n_episodes, record_trajectory=record, seeds=seeds)
        if record:
            _write_trajectory(folder, episode, result)
        if episode in chosen:
            rows.append([episode, float(result.throughput_mb.mean()), *result.throughput_mb])
            print(f"  episode {episode:g}: {result.throughput_mb.mean():.3f} Mb", flush=True)
        if episode == chosen[-1]:
            _write_trace(folder, result, step_s, seeds)
    header = ["episode", "mean_throughput_mb", *_eval_header(n_episodes, seeds)]
    _write_csv(folder / "eval_curve.csv", header, rows)
    return {
        "checkpoints": len(points),
        "f2_episodes": f2_episodes,
        "keep": [str(points[e]) for e in f2_episodes],
    }


def _prune_checkpoints(folder: Path, keep: Iterable[str]) -> None:
    """Delete checkpoints no figure needs (the final model and F2's stay)."""
    keep = {Path(k).resolve() for k in keep}
    for path in (folder / "logs").glob("*/*/rl_model_*_steps.zip"):
        if path.resolve() not in keep:
            path.unlink()


def _evaluate_scripted(folder: Path, spec: dict[str, Any]) -> dict[str, Any]:
    from envs.uav_noma.config import ScenarioConfig
    from experiments.evaluation import evaluate

    n_episodes, seeds = spec["budget"]["n_eval_episodes"], _eval_seeds(spec["budget"])
    result = evaluate(spec["algo"], spec["env_kwargs"], n_episodes, scripted_seed=spec["seed"], seeds=seeds)
    header = ["episode", "mean_throughput_mb", *_eval_header(n_episodes, seeds)]
    _write_csv(
        folder / "eval_curve.csv", header, [[0, float(result.throughput_mb.mean()), *result.throughput_mb]]
    )
    _write_trace(folder, result, ScenarioConfig.from_mapping(spec["env_kwargs"]).step_s, seeds)
    return {}


def _simulate_outage(folder: Path, spec: dict[str, Any]) -> dict[str, Any]:
    import numpy as np

    from envs.uav_noma.config import ScenarioConfig
    from experiments.outage import CLUSTER_SIZES, worst_user_outage

    cfg = ScenarioConfig()
    budget = spec["budget"]
    rows = []
    for access, ratios in (("noma", cfg.split_ratios), ("oma", (0.5,))):
        rng = np.random.default_rng(spec["seed"])  # same draws for NOMA and the OMA control
        outage = worst_user_outage(
            rng, cfg, CLUSTER_SIZES, ratios, budget["outage_draws"], budget["outage_fading"], access=access
        )
        for i, rho in enumerate(ratios):
            for j, n in enumerate(CLUSTER_SIZES):
                rows += [[access, rho, n, d, outage[i, j, d]] for d in range(outage.shape[-1])]
    _write_csv(
        folder / "outage.csv", ["access", "split_ratio", "cluster_size", "draw", "worst_user_outage"], rows
    )
    return {"cluster_sizes": list(CLUSTER_SIZES)}


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for package in ("torch", "stable-baselines3", "sb3-contrib", "rl-zoo3", "gymnasium", "numpy", "scipy"):
        with contextlib.suppress(PackageNotFoundError):
            out[package] = version(package)
    return out


def worker(folder: Path) -> None:
    """Do the run described by ``folder/spec.json``: train (via ``sb3_sdqn.train``), evaluate, mark done."""
    spec = json.loads((folder / SPEC).read_text())
    started = time.time()
    meta: dict[str, Any] = {**spec, "host": socket.gethostname(), "started": started, "versions": _versions()}
    for stale in (
        "eval_curve.csv",
        "trace.csv",
        "outage.csv",
        *[p.name for p in folder.glob("trajectory_ep*.csv")],
    ):
        with contextlib.suppress(FileNotFoundError):
            (folder / stale).unlink()
    if spec["kind"] == "train":
        import shutil

        import torch

        torch.set_num_threads(1)  # the paper's network is tiny: one thread is fastest (and -j shares cores)
        shutil.rmtree(folder / "logs", ignore_errors=True)  # an interrupted run restarts from scratch
        from sb3_sdqn.train import run as train_run

        print(spec["train_command"], flush=True)
        cwd = os.getcwd()
        os.chdir(ROOT)  # the conf-file path is relative to the repository, as in `make train`
        t0 = time.time()  # training only: imports are paid once per worker process
        try:
            train_run(**spec["train"])
        finally:
            os.chdir(cwd)
        meta["train_wall_s"] = time.time() - t0
        t0 = time.time()
        info = _evaluate_trained(folder, spec)
        meta["eval_wall_s"] = time.time() - t0
        if not spec.get("keep_checkpoints"):
            _prune_checkpoints(folder, info.pop("keep"))
        meta.update(info)
    elif spec["kind"] == "scripted":
        meta.update(_evaluate_scripted(folder, spec))
        meta["eval_wall_s"] = time.time() - started
    elif spec["kind"] == "outage":
        meta.update(_simulate_outage(folder, spec))
    else:
        raise ValueError(f"kind={spec['kind']!r} is invalid: expected train, scripted or outage")
    meta["finished"] = time.time()
    meta["wall_s"] = meta["finished"] - started
    mark_done(folder, meta)


# ---------------------------------------------------------------------- the campaign (parent)
@dataclass
class Outcome:
    run: Run
    status: str  # done | skipped | locked | failed
    wall_s: float = 0.0
    detail: str = ""


def _check_budget(folder: Path, budget: Budget) -> None:
    meta = json.loads((folder / META).read_text())
    if meta.get("budget") != budget.as_dict():
        raise SystemExit(
            f"{folder} was done with budget {meta.get('budget', {}).get('name')!r}, not {budget.name!r}: "
            "use another --results folder for another budget (results of two budgets never mix)"
        )


def _pool_init() -> None:
    os.chdir(ROOT)  # conf-file paths are relative to the repository, as in `make train`


def _pool_task(folder: str) -> bool:
    """Run :func:`worker` in a pool process with its stdout and stderr (C level too) in ``worker.log``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    ok = False
    with open(Path(folder) / "worker.log", "w") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            worker(Path(folder))
            ok = True
        except (Exception, SystemExit):  # sb3_sdqn.train reports a failure as SystemExit(code)
            traceback.print_exc()
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
    return ok


def _start(run: Run, budget: Budget, results: Path, force: bool, keep_checkpoints: bool) -> Path | None:
    """Claim ``run`` and write its ``spec.json``; None if it is done or someone else holds it."""
    folder = run.folder(results)
    if is_done(folder) or not claim(folder, force=force):
        return None
    try:
        spec = make_spec_json(run, budget, results)
        spec["keep_checkpoints"] = keep_checkpoints
        _write_atomic(folder / SPEC, json.dumps(spec, indent=2))
        with contextlib.suppress(FileNotFoundError):
            (folder / FAILED).unlink()
    except BaseException:
        release(folder)
        raise
    return folder


def _finish(run: Run, folder: Path, ok: bool, wall_s: float, error: str = "") -> Outcome:
    try:
        if ok and is_done(folder):
            return Outcome(run, "done", wall_s)
        log = folder / "worker.log"
        tail = log.read_text(errors="replace").splitlines()[-5:] if log.is_file() else []
        detail = "\n".join([error, *tail]).strip()
        _write_atomic(folder / FAILED, detail + "\n")
        return Outcome(run, "failed", wall_s, detail.replace("\n", "\n    "))
    finally:
        release(folder)


class _Pool:
    """``jobs`` long-lived, spawned worker processes; a dead one is replaced by a fresh pool."""

    def __init__(self, jobs: int) -> None:
        import multiprocessing

        self.jobs = jobs
        self.context = multiprocessing.get_context("spawn")
        self.executor = self._new()

    def _new(self) -> Any:
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=self.context, initializer=_pool_init)

    def submit(self, folder: Path) -> Any:
        return self.executor.submit(_pool_task, str(folder))

    def result(self, future: Any) -> tuple[bool, str]:
        from concurrent.futures.process import BrokenProcessPool

        try:
            return future.result(), ""
        except BrokenProcessPool as exc:  # a worker died (killed, out of memory): start afresh
            self.executor.shutdown(wait=False, cancel_futures=True)
            self.executor = self._new()
            return False, f"worker process died: {exc}"

    def close(self, interrupted: bool) -> None:
        if interrupted:  # stop this campaign's own worker processes
            for process in list(getattr(self.executor, "_processes", {}).values()):
                process.terminate()
        self.executor.shutdown(wait=not interrupted, cancel_futures=True)


def _report(outcomes: list[Outcome], outcome: Outcome) -> None:
    from tqdm import tqdm

    outcomes.append(outcome)
    if outcome.status != "skipped":  # tqdm.write: printed above the progress bar, not through it
        tqdm.write(f"[{outcome.status:6}] {outcome.run.name} ({outcome.wall_s:.0f} s)", file=sys.stdout)
        if outcome.detail:
            tqdm.write(f"    {outcome.detail}", file=sys.stdout)
        sys.stdout.flush()


def _log_invocation(
    results: Path, started: float, budget: Budget, jobs: int, runs: int, outcomes: list
) -> None:
    entry = {
        "started": started,
        "finished": time.time(),
        "wall_s": time.time() - started,
        "budget": budget.name,
        "jobs": jobs,
        "host": socket.gethostname(),
        "cpu_count": os.cpu_count(),
        **{s: sum(o.status == s for o in outcomes) for s in ("done", "skipped", "locked", "failed")},
        "requested": runs,
    }
    with open(results / CAMPAIGN_LOG, "a") as file:
        file.write(json.dumps(entry) + "\n")


def run_campaign(
    runs: Sequence[Run],
    budget: Budget,
    results: Path,
    jobs: int = 2,
    force: bool = False,
    keep_checkpoints: bool = False,
    progress: bool = False,
) -> list[Outcome]:
    """Do every run not done yet, ``jobs`` at a time; log the call in ``<results>/campaign_log.jsonl``.

    Runs are claimed one at a time, when a worker is free (a queued run stays free for other
    processes). Workers are ``jobs`` long-lived processes (spawned, one torch thread each): a run's
    imports and torch set-up are paid once per worker, not once per run, and every run seeds
    everything itself, so its results do not depend on what the worker ran before.

    :param progress: show a progress bar on stderr: runs finished of all (those done before this call
        count from the start, so the rate and ETA are this call's), redrawn at least every
        :data:`PROGRESS_REFRESH_S` seconds.
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    from tqdm import tqdm

    if jobs < 1:
        raise ValueError(f"jobs={jobs!r} is invalid: expected an integer ≥ 1")
    results = results.resolve()
    results.mkdir(parents=True, exist_ok=True)
    finished = set()
    for run in runs:  # before anything starts: results of two budgets never mix
        if is_done(run.folder(results)):
            _check_budget(run.folder(results), budget)
            finished.add(run.folder(results))
    # Inherited by the spawned workers: one thread each (set before torch is imported), unbuffered logs,
    # and sb3_sdqn.train's traceback on a failure (in worker.log) instead of a one-line summary.
    for name, value in {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}.items():
        os.environ[name] = value
    os.environ.setdefault("SB3_SDQN_TRACEBACK", "1")
    started, outcomes, pending = time.time(), [], list(runs)
    bar = tqdm(
        total=len(runs),
        initial=len(finished),
        desc="campaign",
        unit="run",
        file=sys.stderr,
        disable=not progress,
    )

    def report(outcome: Outcome) -> None:
        _report(outcomes, outcome)
        if outcome.run.folder(results) not in finished:  # those are in the bar's start already
            bar.update()

    in_flight: dict[Any, tuple[Run, Path, float]] = {}
    pool = _Pool(jobs)
    try:
        while pending or in_flight:
            while pending and len(in_flight) < jobs:
                run = pending.pop(0)
                try:
                    folder = _start(run, budget, results, force, keep_checkpoints)
                except Exception as exc:  # e.g. an invalid config: this run fails, the campaign goes on
                    report(Outcome(run, "failed", 0.0, f"{type(exc).__name__}: {exc}"))
                    continue
                if folder is None:
                    report(Outcome(run, "skipped" if is_done(run.folder(results)) else "locked"))
                else:
                    in_flight[pool.submit(folder)] = (run, folder, time.time())
            if in_flight:
                for future in wait(in_flight, timeout=PROGRESS_REFRESH_S, return_when=FIRST_COMPLETED)[0]:
                    run, folder, t0 = in_flight.pop(future)
                    ok, error = pool.result(future)
                    report(_finish(run, folder, ok, time.time() - t0, error))
                bar.refresh()  # the elapsed time moves on while runs of minutes are in flight
    finally:
        bar.close()
        pool.close(interrupted=bool(in_flight))
        for _, folder, _ in in_flight.values():  # interrupted: free the claimed runs
            release(folder)
        _log_invocation(results, started, budget, jobs, len(runs), outcomes)
    return outcomes


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.campaign", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--budget", choices=("paper", "smoke"), default=None, help="paper: 300 episodes (default)"
    )
    parser.add_argument("--episodes", type=int, default=None, help="paper settings with N training episodes")
    parser.add_argument(
        "--eval-every", type=int, default=None, help="episodes between evaluation checkpoints (default: ~30)"
    )
    parser.add_argument(
        "--eval-set",
        choices=("evaluation", "validation"),
        default="evaluation",
        help="episodes to evaluate on: the reported evaluation episodes, or validation ones for tuning",
    )
    parser.add_argument("--seeds", type=int, default=5, help="training seeds per variant (F4: --f4-seeds)")
    parser.add_argument("--f4-seeds", type=int, default=3)
    parser.add_argument("-j", "--jobs", type=int, default=2, help="runs at once (one core each)")
    parser.add_argument("--results", type=Path, default=ROOT / "results")
    parser.add_argument("--only", default=None, help=f"comma-separated figures, of {','.join(FIGURES)}")
    parser.add_argument(
        "--variants", default=None, help="comma-separated variants (e.g. sdqn,dqn): only these"
    )
    parser.add_argument(
        "--force", action="store_true", help="break locks held by other hosts or live processes"
    )
    parser.add_argument("--keep-checkpoints", action="store_true", help="keep every checkpoint zip")
    parser.add_argument("--list", action="store_true", help="print the runs and their state, run nothing")
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (runs done, ETA) on stderr"
    )
    parser.add_argument("--worker", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.eval_every is not None and args.eval_every < 1:
        parser.error(f"--eval-every {args.eval_every}: expected an integer ≥ 1")
    if args.budget == "smoke":
        args.seeds, args.f4_seeds = min(args.seeds, 2), min(args.f4_seeds, 2)
    return args


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if args.worker is not None:
        try:
            worker(args.worker)
        except BaseException:
            traceback.print_exc()
            return 1
        return 0
    signal.signal(signal.SIGTERM, _interrupt)  # a scheduler's kill cleans up like Ctrl-C
    budget = budget_for(args.budget, args.episodes, args.eval_set)
    if args.eval_every is not None:
        budget = dataclasses.replace(
            budget, name=f"{budget.name}-every{args.eval_every}", eval_every=args.eval_every
        )
    figures = None if args.only is None else [f.strip() for f in args.only.split(",") if f.strip()]
    variants = None if args.variants is None else [v.strip() for v in args.variants.split(",") if v.strip()]
    runs = select_runs(figures, budget, args.seeds, args.f4_seeds, variants)
    if args.list:
        for run in runs:
            folder = run.folder(args.results)
            state = "done" if is_done(folder) else "locked" if (folder / LOCK).exists() else "todo"
            print(f"{state:6} {run.name}")
        return 0
    print(
        f"campaign: {len(runs)} runs, budget {budget.name} ({budget.episodes} episodes, evaluation every "
        f"{budget.eval_every}), -j {args.jobs}, results in {args.results}",
        flush=True,
    )
    outcomes = run_campaign(
        runs, budget, args.results, args.jobs, args.force, args.keep_checkpoints, not args.no_progress
    )
    counts = {s: sum(o.status == s for o in outcomes) for s in ("done", "skipped", "locked", "failed")}
    print("campaign: " + ", ".join(f"{n} {s}" for s, n in counts.items()), flush=True)
    return 1 if counts["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
