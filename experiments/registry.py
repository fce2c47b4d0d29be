"""The experiments as data: every run, the runs each figure reads, the claims and the budgets.

This module is the one place where a run key ``<figure>/<variant>`` is spelled out (MODEL.md §11, §12,
§14). Other modules refer to runs through its constants (:data:`SDQN`, :data:`GREEDY`, ...) and helpers
(:func:`run_key`, :func:`f4_key`, :func:`ladder_key`, :func:`sdqn_plus_key`), never through string
literals, so renaming a run or moving it to another figure is one edit here.

It is pure data: nothing here reads a results folder, trains, evaluates or plots. It sits at the bottom
of the layers of ``experiments/`` (``registry`` ← ``results`` ← ``metrics`` ← the campaign, the
figures, the report and the check).

Runs that several figures share (SDQN with the paper's settings is the NOMA curve of F1, the
re-clustering curve of F3, the SDQN-3D curve of F5, the (3, 6) / 10 m/s / 29 dBm point of F4 and the
model of F2) are trained once, under the figure named in their key; :data:`FIGURE_RUNS` says which runs
each figure reads. Identical configurations trained twice would differ only by noise.

The regimes (MODEL.md §13) are an axis of the run table. Every run above is in the *generalization
regime* (destinations redrawn every episode, a new map per evaluation episode), and its key is the plain
``<figure>/<variant>``. The runs of F1, F2, F3, F5 and T1 are repeated in the *paper regime*: key
``<figure>/<variant>@paper`` (:func:`in_regime`), and training seed s trains and is evaluated on the one
scenario ``scenario_seed = 1000 + s`` (:func:`scenario_seed`) with the paper's start
(:data:`PAPER_REGIME_ENV`); the figures of that regime are
``F1_paper``, ``F2_paper``, ``F3_paper``, ``F5_paper`` and ``T1_paper`` (:func:`figure_id`).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from envs.uav_noma.config import PAPER_USER_START_RADIUS_M, ScenarioConfig

ROOT = Path(__file__).resolve().parents[1]
"""The repository (conf-file paths and the default ``results/`` and ``docs/`` are relative to it)."""
ENV_ID = "UAVNoma-v0"
FINAL_FRACTION = 5 / 6
"""Evaluation points after this fraction of the budget are the "final" ones (ε = 0 from 250/300 on)."""
F2_FRACTIONS = (1 / 3, 5 / 6)
"""F2's checkpoints: episodes 100 and 250 of 300 (paper §V), scaled to the budget."""
DIAGNOSTIC_SEEDS = 3
"""Seeds of a D1 diagnostic run: enough for a CI; they explain a result, they are not a claim."""
SDQN_PLUS_V1_ALGO = "sdqn_plus_v1"
"""zoo_configs/sdqn_plus_v1.yml: the first SDQN+, the base of the candidates, the ablations and the ladder."""
DQN_FAMILY = (
    "sdqn", "mutual", "sdqn2d", "sdqn_nomask", "sdqn_oma", "sdqn_norecluster", "dqn", "sdqn_plus",
    SDQN_PLUS_V1_ALGO,
)  # fmt: skip


# ---------------------------------------------------------------------- run keys
def run_key(figure: str, variant: str) -> str:
    """The key of a run: ``<figure>/<variant>``, also its folder under the results root."""
    return f"{figure}/{variant}"


def split_key(key: str) -> tuple[str, str]:
    """``(figure, variant)`` of a run key."""
    figure, variant = key.split("/")
    return figure, variant


# ---------------------------------------------------------------------- regimes (MODEL.md §13)
PAPER_REGIME = "paper"
"""One scenario per training seed in training and evaluation (as the authors' code): T1's primary rows."""
GENERALIZATION = "generalization"
"""Destinations redrawn every episode, a new map per evaluation episode: every run before the regime axis."""
REGIMES = (PAPER_REGIME, GENERALIZATION)
"""Both regimes, the primary first (the report's order)."""
REGIME_SEPARATOR = "@"
SCENARIO_SEED_BASE = 1000
"""Training seed s of the paper regime plays the scenario ``scenario_seed = 1000 + s``.

Why an offset, not s itself: the scenario's map is drawn from ``default_rng(scenario_seed)`` and the
episode's UAV starts from the reset seed's generator, the same stream for the same integer; 1000 + s
shares no integer with the training seeds (0, 1, …, 999), the evaluation (10000–10019) and validation
(20000–20019) seeds or the ladder's ``map_seed = 7``. One scenario per seed, not one for all: the CI over
seeds then covers the scenario as well as the training noise, so a claim is not about one map alone."""
REGIME_TEXT = {
    PAPER_REGIME: "training seed s trains and is evaluated on one fixed scenario, scenario_seed = 1000 + s, "
    "which fixes map, debris and destinations; only the UAV starts and the fading change between episodes; "
    f"users start as the paper's, in three pairs {PAPER_USER_START_RADIUS_M:g} m from the CCC "
    f"(user_start_radius_m = {PAPER_USER_START_RADIUS_M:g}), so the first interval serves 2 users per UAV",
    GENERALIZATION: "destinations redrawn every episode; each evaluation episode on a map of its own, never "
    "trained on; users start as in the paper regime, in three pairs "
    f"{PAPER_USER_START_RADIUS_M:g} m from the CCC, the default start",
}
"""What each regime fixes and what it draws, for captions and the report."""
PAIRING_TEXT = {
    PAPER_REGIME: "here seed s of both groups trains and is evaluated on the same scenario, so pairing takes "
    "the scenario's own difficulty out of the seed-to-seed spread (a reading chosen after the runs; the "
    "verdict keeps the rule of MODEL.md §11)",
    GENERALIZATION: "here seed s of both groups shares only the seed's training stream and the 20 "
    "evaluation episodes every run plays, so pairing removes less than in the paper regime",
}
"""What a seed's two runs share in each regime: why T1's paired column means more in the paper regime."""
REGIME_FIGURES = ("F1", "F2", "F3", "F5", "T1")
"""The figures repeated in the paper regime (T1 with every claim; F6's simulation has no scenario)."""


def scenario_seed(seed: int) -> int:
    """The paper regime's scenario of training seed ``seed`` (:data:`SCENARIO_SEED_BASE` + seed)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SCENARIO_SEED_BASE:
        raise ValueError(f"seed={seed!r} is invalid: expected an integer in [0, {SCENARIO_SEED_BASE})")
    return SCENARIO_SEED_BASE + seed


PAPER_REGIME_ENV = {"user_start_radius_m": PAPER_USER_START_RADIUS_M}
"""What the paper regime sets besides its scenario: the paper's start (MODEL.md §3.3, §13.2).

Why in the regime, not only in the default: the paper regime is the authors' set-up, and theirs serves
"2 users each" in the first 60 s, whatever a later default becomes."""
GENERALIZATION_REGIME_ENV: dict[str, Any] = {}
"""What the generalization regime sets besides its variant's env: nothing, so users start at the default,
the paper's three pairs (:data:`PAPER_USER_START_RADIUS_M`, MODEL.md §3.3, §13.2).

History: its runs were made with every user on the CCC (r = 0), the default until 2026-12-22; it pinned
r = 0 from then until all 220 of them were redone at r = 150, so none was ever stale (MODEL.md §13.2)."""


def regime_env_kwargs(regime: str, seed: int | None) -> dict[str, Any]:
    """The env overrides of a regime for training seed ``seed`` (training and evaluation envs alike).

    The generalization regime's do not depend on the seed (``None`` allowed); the paper regime's do.
    """
    _check_regime(regime)
    if regime == PAPER_REGIME:
        return {"scenario_seed": scenario_seed(seed), **PAPER_REGIME_ENV}
    return dict(GENERALIZATION_REGIME_ENV)


def regime_start_m(regime: str) -> float:
    """``user_start_radius_m`` (m) a regime's runs play unless their variant sets one: the regime's own
    value, else the scenario's default (the paper's, :data:`PAPER_USER_START_RADIUS_M`)."""
    default = ScenarioConfig().user_start_radius_m
    return float(regime_env_kwargs(regime, 0).get("user_start_radius_m", default))


def _check_regime(regime: str) -> None:
    if regime not in REGIMES:
        raise ValueError(f"regime={regime!r} is invalid: expected one of {list(REGIMES)}")


def in_regime(key: str, regime: str) -> str:
    """The key of run ``key`` (a generalization-regime key) in ``regime``: itself, or ``<key>@paper``."""
    _check_regime(regime)
    if REGIME_SEPARATOR in key:
        raise ValueError(f"key={key!r} is invalid: expected a generalization-regime key (no '@')")
    return key if regime == GENERALIZATION else f"{key}{REGIME_SEPARATOR}{regime}"


def regime_of(key: str) -> str:
    """The regime of a run key (``F1/sdqn@paper``: paper; ``F1/sdqn``: generalization)."""
    _, sep, regime = key.partition(REGIME_SEPARATOR)
    return regime if sep else GENERALIZATION


def base_key(key: str) -> str:
    """The generalization-regime key of a run key (``F1/sdqn@paper`` → ``F1/sdqn``)."""
    return key.partition(REGIME_SEPARATOR)[0]


def figure_id(figure: str, regime: str) -> str:
    """``figure`` in ``regime``: ``F1`` (generalization) or ``F1_paper``, also the name of its files."""
    _check_regime(regime)
    return figure if regime == GENERALIZATION else f"{figure}_{regime}"


# The paper's figures (F1–F6) and its claims table (T1).
SDQN = run_key("F1", "sdqn")
SDQN_OMA = run_key("F1", "sdqn_oma")
SDQN_LR_HIGH = run_key("F1", "sdqn_lr0.01")
SDQN_OMA_LR_HIGH = run_key("F1", "sdqn_oma_lr0.01")
SDQN_NORECLUSTER = run_key("F3", "sdqn_norecluster")
MUTUAL = run_key("F3", "mutual")
DQN = run_key("F5", "dqn")
SDQN2D = run_key("F5", "sdqn2d")
SDQN_NOMASK = run_key("F5", "sdqn_nomask")
MASKPPO = run_key("F5", "maskppo")
CIRCULAR = run_key("F5", "circular")
GREEDY = run_key("F5", "greedy")
RANDOM = run_key("F5", "random")
SDQN_CHANNEL_PAPER = run_key("T1", "sdqn_channel_paper")
SDQN_OMA_CHANNEL_PAPER = run_key("T1", "sdqn_oma_channel_paper")
OUTAGE = run_key("F6", "outage")
# D1, beyond the paper: the likely reasons SDQN loses, tested (docs/RESULTS.md, "Where SDQN loses").
SDQN_USER_OFFSETS = run_key("D1", "sdqn_user_offsets")
SDQN_NO_FADING = run_key("D1", "sdqn_no_fading")
SDQN_BANDIT = run_key("D1", "sdqn_bandit")
GREEDY_NO_FADING = run_key("D1", "greedy_no_fading")
# Beyond the paper: SDQN+, its ladder and its ablations (docs/RESULTS.md, "What makes SDQN learn").
SDQN_PLUS = run_key("F7", "sdqn_plus")  # zoo_configs/sdqn_plus.yml, the current SDQN+
SDQN_PLUS_V1 = run_key("F7", "sdqn_plus_v1")  # zoo_configs/sdqn_plus_v1.yml: the ablations' and ladder's base
GREEDY_ONE_MAP_NO_FADING = run_key("L", "greedy_one_map_no_fading")
GREEDY_ONE_MAP = run_key("L", "greedy_one_map")


# ---------------------------------------------------------------------- the run table
@dataclass(frozen=True)
class RunSpec:
    """One variant of one figure; a campaign expands it over seeds.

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
    :param regime: :data:`GENERALIZATION` or :data:`PAPER_REGIME` (MODEL.md §13); a paper-regime run's
        variant ends in ``@paper`` and each of its seeds gets :func:`regime_env_kwargs` on top of
        ``env_kwargs``.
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
    regime: str = GENERALIZATION

    def __post_init__(self) -> None:
        _check_regime(self.regime)
        if regime_of(self.key) != self.regime:
            raise ValueError(
                f"variant={self.variant!r} is invalid for regime={self.regime!r}: expected the key "
                f"in_regime(<key>, {self.regime!r}) gives"
            )

    @classmethod
    def at(cls, key: str, label: str, kind: str, algo: str, **options: Any) -> RunSpec:
        """The spec of the run ``key`` (``<figure>/<variant>``): the table below names runs by key."""
        return cls(*split_key(key), label, kind, algo, **options)

    @property
    def key(self) -> str:
        return run_key(self.figure, self.variant)

    def seed_env_kwargs(self, seed: int | None) -> dict[str, Any]:
        """The variant's env overrides for training seed ``seed``: ``env_kwargs`` and the regime's.

        The paper regime's win (its scenario is the regime); the generalization regime's pinned start
        gives way to a variant's own.
        """
        regime = regime_env_kwargs(self.regime, seed)
        if self.regime == GENERALIZATION:
            return {**regime, **self.env_kwargs}
        return {**self.env_kwargs, **regime}


F4_SCENARIOS = ((3, 6), (4, 10))
F4_SPEEDS_MPS = (2.0, 5.0, 10.0, 20.0)
F4_POWERS_DBM = (23.0, 29.0)
F4_SMOKE_SPEEDS_MPS = (5.0, 10.0)
DEFAULT_SCENARIO = {"n_uavs": 3, "n_users": 6, "max_user_speed_mps": 10.0, "max_tx_power_dbm": 29.0}


F4_POLICIES = ("sdqn", "greedy")
"""F4 trains SDQN per point; the greedy reference (beyond the paper, as in F5) shows what the point allows."""
F4_DEFAULT_KEYS = {"sdqn": SDQN, "greedy": GREEDY}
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
    return run_key("F4", f4_variant(n_uavs, n_users, speed_mps, power_dbm, policy))


def _f4_spec(n_uavs: int, n_users: int, speed: float, power: float, policy: str) -> RunSpec:
    point = f4_point(n_uavs, n_users, speed, power)
    label = f"U={n_uavs}, K={n_users}, V_max={speed:g} m/s, P_max={power:g} dBm"
    smoke = speed in F4_SMOKE_SPEEDS_MPS
    key = f4_key(n_uavs, n_users, speed, power, policy)
    if policy == "greedy":
        return RunSpec.at(
            key, f"greedy, {label}", "scripted", "greedy", env_kwargs=point, seeds="one", smoke=smoke
        )
    return RunSpec.at(
        key, label, "train", "sdqn", env_kwargs=point, seeds="f4", eval_points="final", smoke=smoke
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
    "L3": ("+ unseen maps (the generalization regime)", {}, {}),
}
"""The learning ladder of SDQN+ (and of v1): each rung adds one difficulty to the one below."""
LADDER_GREEDY = {"L0": GREEDY_ONE_MAP_NO_FADING, "L1": GREEDY_ONE_MAP, "L2": GREEDY_ONE_MAP, "L3": GREEDY}
"""The greedy reference on each rung's env (γ does not change a one-step look-ahead)."""
SDQN_PLUS_HEAD = {"net_arch": [128, 128], "action_blocks": [[7, 1], [7, 3], [7, 9], [7, 9], [7, 9]]}
SDQN_PLUS_ABLATIONS: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    # variant: (ingredient removed, hyperparameter overrides, env overrides); zoo_configs/sdqn_plus_v1.yml
    "no_shaping": ("the action-mean shaping", {}, {"reward_shaping": "none"}),
    "no_own_turn": ("own-turn bootstrapping", {"bootstrap": "next_turn"}, {}),
    "no_branching": ("action branching", {"policy_kwargs": {**SDQN_PLUS_HEAD, "dueling": True}}, {}),
    "no_dueling": ("the dueling head", {"policy_kwargs": {**SDQN_PLUS_HEAD, "branching": True}}, {}),
    "no_user_offsets": ("users' offsets in the state", {}, {"observe_user_offsets": False}),
}
"""One ingredient of SDQN+ v1 removed at a time (the ablation table of docs/RESULTS.md)."""
SDQN_PLUS_CANDIDATES: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    # variant: (what replaces an ingredient, hyperparameter overrides, env overrides)
    "mean_rate": (
        "mean-rate potential (Φ = the mean-channel reward / (1 − γ)) instead of the action mean",
        {},
        {"reward_shaping": "mean_rate", "shaping_scale": 50.0},
    ),
    "mean_rate_set": (
        "the mean-rate potential and a set encoder of the own users (Deep Sets)",
        {"policy_kwargs": {**SDQN_PLUS_HEAD, "branching": True, "dueling": True, "set_key": "users"}},
        {"reward_shaping": "mean_rate", "shaping_scale": 50.0, "observe_user_set": True},
    ),
}
"""SDQN+ v1 with one ingredient replaced by a candidate chosen on validation episodes (MODEL.md §14).

The candidate that won (a per-agent potential and a set encoder, 3 seeds ``F7/sdqn_plus_agent_potential_set``,
moved to ``F7/sdqn_plus``: the same configuration) is zoo_configs/sdqn_plus.yml (:data:`SDQN_PLUS`)."""
LONG_EXPLORATION = {"exploration_fraction": 0.8333333333333334}
"""ε reaching 0 after 5/6 of the budget (250 of 300 episodes): SDQN+'s schedule before 2026-12-17's switch."""
SDQN_PLUS_NEXT: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    # variant: (what is changed, hyperparameter overrides, env overrides); zoo_configs/sdqn_plus.yml
    "long_exploration": (
        "ε reaching 0 at 5/6 of the budget (exploration_fraction 5/6) instead of half",
        LONG_EXPLORATION,
        {},
    ),
    "no_action_gap": (
        "α = 0 (no advantage learning) and ε reaching 0 at 5/6 of the budget",
        {"action_gap": 0.0, **LONG_EXPLORATION},
        {},
    ),
    "global_reward": (
        "the global reward (each UAV's own-turn sum collects every user's rate) instead of the local one, "
        "no advantage learning, and ε reaching 0 at 5/6 of the budget",
        {"replay_buffer_kwargs": {"potential_key": "agent_potential"}, "action_gap": 0.0, **LONG_EXPLORATION},
        {"agent_rewards": False},
    ),
}
"""SDQN+ (zoo_configs/sdqn_plus.yml) with one ingredient changed (MODEL.md §14): the SDQN+ of before each
ingredient that won, newest first.

``long_exploration`` is the SDQN+ of before the short exploration schedule (its 5 seeds moved from
``F7/sdqn_plus``: the same configuration; the short schedule's 5 seeds, the candidate
``F7/sdqn_plus_short_exploration`` chosen on validation probes, are now ``F7/sdqn_plus``).
``no_action_gap`` is the SDQN+ of before advantage learning (its 5 seeds moved from ``F7/sdqn_plus``: the
same configuration; advantage learning's 5 seeds, ``F7/sdqn_plus_action_gap``, became ``F7/sdqn_plus``).
``global_reward`` is the SDQN+ of before the local reward (its 5 seeds moved from ``F7/sdqn_plus`` then:
the same configuration, which had no advantage learning either). Each pins what changed after it, so
every row stays the configuration its runs were trained with."""


SDQN_PLUS_POLICY = {**SDQN_PLUS_HEAD, "branching": True, "dueling": True, "set_key": "users"}
"""zoo_configs/sdqn_plus.yml's policy_kwargs: a removal that touches the head spells out the rest."""
SDQN_PLUS_BUFFER = {"potential_key": "agent_potential", "reward_key": "agent_rewards"}
"""zoo_configs/sdqn_plus.yml's replay_buffer_kwargs (PerAgentReplayBuffer's per-agent potential, reward)."""
SDQN_PLUS_REMOVALS: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    # variant: (ingredient removed, hyperparameter overrides, env overrides); zoo_configs/sdqn_plus.yml.
    # Named minus_* (v1's removals are no_*); the table of docs/RESULTS.md, most structural first.
    "minus_own_turn": (
        "own-turn bootstrapping (the next UAV's view, as in the paper; the per-agent potential and the "
        "local reward, which live in the own-turn buffer, go with it)",
        {"bootstrap": "next_turn", "replay_buffer_kwargs": {}},
        {},
    ),
    "minus_branching": (
        "action branching (one head over all 217 actions)",
        {"policy_kwargs": {k: v for k, v in SDQN_PLUS_POLICY.items() if k != "branching"}},
        {},
    ),
    "minus_dueling": (
        "the dueling head",
        {"policy_kwargs": {k: v for k, v in SDQN_PLUS_POLICY.items() if k != "dueling"}},
        {},
    ),
    "minus_set_encoder": (
        "the set encoder of the own users (the flat state keeps their offsets)",
        {"policy_kwargs": {k: v for k, v in SDQN_PLUS_POLICY.items() if k != "set_key"}},
        {"observe_user_set": False},
    ),
    "minus_potential": (
        "the per-agent potential (no shaping)",
        {"replay_buffer_kwargs": {k: v for k, v in SDQN_PLUS_BUFFER.items() if k != "potential_key"}},
        {},
    ),
    "minus_action_gap": ("advantage learning (α = 0)", {"action_gap": 0.0}, {}),
    "minus_local_reward": (
        "the local reward (each UAV's own-turn sum collects every user's rate)",
        {"replay_buffer_kwargs": {k: v for k, v in SDQN_PLUS_BUFFER.items() if k != "reward_key"}},
        {"agent_rewards": False},
    ),
    "minus_user_offsets": (
        "users' offsets (in the flat state and the set encoder: eq. 22's state, plus cluster size and "
        "time-to-go)",
        {"policy_kwargs": {k: v for k, v in SDQN_PLUS_POLICY.items() if k != "set_key"}},
        {"observe_user_offsets": False, "observe_user_set": False},
    ),
}
"""One ingredient of SDQN+ (zoo_configs/sdqn_plus.yml) removed at a time, everything else as it is."""


LADDER_CONFIGS: dict[str, tuple[str, str, str]] = {
    # name: (label, algo, its L3 run: the generalization regime, trained once under F7)
    "sdqn_plus": ("SDQN+", "sdqn_plus", SDQN_PLUS),
    "sdqn_plus_v1": ("SDQN+ v1", SDQN_PLUS_V1_ALGO, SDQN_PLUS_V1),
}
"""The configurations that climb :data:`LADDER`, the current SDQN+ first."""


def ladder_key(rung: str, config: str = "sdqn_plus") -> str:
    """The run of ``config`` (:data:`LADDER_CONFIGS`) on one rung of :data:`LADDER`: its own ``L/`` run, or
    the configuration's own F7 run on L3 (the generalization regime)."""
    if config not in LADDER_CONFIGS:
        raise ValueError(f"config={config!r} is invalid: expected one of {list(LADDER_CONFIGS)}")
    _, params, env_kwargs = LADDER[rung]
    if not params and not env_kwargs:  # the generalization regime: the F7 run itself
        return LADDER_CONFIGS[config][2]
    return run_key("L", f"{config}_{rung}")


def ladder_keys() -> list[str]:
    """Every ``L/`` run of :data:`LADDER_CONFIGS` (L3 is the configurations' F7 runs), table order."""
    return [
        ladder_key(rung, config)
        for config in LADDER_CONFIGS
        for rung in LADDER
        if ladder_key(rung, config) != LADDER_CONFIGS[config][2]
    ]


def sdqn_plus_key(name: str) -> str:
    """The run of SDQN+ v1 with one of :data:`SDQN_PLUS_CANDIDATES` or :data:`SDQN_PLUS_ABLATIONS`, or of
    SDQN+ with one of :data:`SDQN_PLUS_REMOVALS` or :data:`SDQN_PLUS_NEXT`."""
    if name not in {**SDQN_PLUS_CANDIDATES, **SDQN_PLUS_ABLATIONS, **SDQN_PLUS_REMOVALS, **SDQN_PLUS_NEXT}:
        raise ValueError(
            f"name={name!r} is invalid: expected a key of SDQN_PLUS_CANDIDATES, _ABLATIONS, _REMOVALS, _NEXT"
        )
    return run_key("F7", f"sdqn_plus_{name}")


def _ladder_specs() -> list[RunSpec]:
    specs = []
    for config, (label, algo, _) in LADDER_CONFIGS.items():
        for rung, (adds, params, env_kwargs) in LADDER.items():
            if ladder_key(rung, config) == LADDER_CONFIGS[config][2]:  # L3: trained once, under F7
                continue
            specs.append(
                RunSpec.at(
                    ladder_key(rung, config),
                    f"{label}, {rung}: {adds}",
                    "train",
                    algo,
                    params=params,
                    env_kwargs=env_kwargs,
                    seeds="diagnostic",
                    smoke=False,
                )
            )
    for key, env_kwargs in ((GREEDY_ONE_MAP_NO_FADING, {**NO_FADING, **ONE_MAP}), (GREEDY_ONE_MAP, ONE_MAP)):
        label = split_key(key)[1].replace("_", " ")
        specs.append(
            RunSpec.at(key, label, "scripted", "greedy", env_kwargs=env_kwargs, seeds="one", smoke=False)
        )
    return specs


def _f7_specs() -> list[RunSpec]:
    specs = [RunSpec.at(SDQN_PLUS, "SDQN+", "train", "sdqn_plus")]
    for name, (removed, params, env_kwargs) in SDQN_PLUS_REMOVALS.items():
        specs.append(
            RunSpec.at(
                sdqn_plus_key(name),
                f"SDQN+ without {removed}",
                "train",
                "sdqn_plus",
                params=params,
                env_kwargs=env_kwargs,
                smoke=False,
            )
        )
    for name, (added, params, env_kwargs) in SDQN_PLUS_NEXT.items():
        specs.append(
            RunSpec.at(
                sdqn_plus_key(name),
                f"SDQN+ with {added}",
                "train",
                "sdqn_plus",
                params=params,
                env_kwargs=env_kwargs,
                smoke=False,
            )
        )
    specs.append(RunSpec.at(SDQN_PLUS_V1, "SDQN+ v1", "train", SDQN_PLUS_V1_ALGO))
    for name, (replaced, params, env_kwargs) in SDQN_PLUS_CANDIDATES.items():
        specs.append(
            RunSpec.at(
                sdqn_plus_key(name),
                f"SDQN+ v1 with {replaced}",
                "train",
                SDQN_PLUS_V1_ALGO,
                params=params,
                env_kwargs=env_kwargs,
                smoke=False,
            )
        )
    for name, (removed, params, env_kwargs) in SDQN_PLUS_ABLATIONS.items():
        specs.append(
            RunSpec.at(
                sdqn_plus_key(name),
                f"SDQN+ v1 without {removed}",
                "train",
                SDQN_PLUS_V1_ALGO,
                params=params,
                env_kwargs=env_kwargs,
                smoke=False,
            )
        )
    return specs


_GENERALIZATION_RUNS: tuple[RunSpec, ...] = (
    RunSpec.at(SDQN, "SDQN-3D (NOMA, lr 1e-3)", "train", "sdqn", record_f2=True),
    RunSpec.at(SDQN_OMA, "OMA, lr 1e-3", "train", "sdqn_oma"),
    RunSpec.at(SDQN_LR_HIGH, "NOMA, lr 1e-2", "train", "sdqn", params=LR_HIGH),
    RunSpec.at(SDQN_OMA_LR_HIGH, "OMA, lr 1e-2", "train", "sdqn_oma", params=LR_HIGH),
    RunSpec.at(SDQN_NORECLUSTER, "SDQN, no re-clustering", "train", "sdqn_norecluster"),
    RunSpec.at(MUTUAL, "mutual learning (equal clusters)", "train", "mutual"),
    RunSpec.at(DQN, "independent DQN", "train", "dqn"),
    RunSpec.at(SDQN2D, "SDQN-2D", "train", "sdqn2d"),
    RunSpec.at(SDQN_NOMASK, "SDQN-3D, no mask", "train", "sdqn_nomask"),
    RunSpec.at(MASKPPO, "MaskablePPO", "train", "maskppo"),
    RunSpec.at(CIRCULAR, "circular", "scripted", "circular", seeds="one"),
    RunSpec.at(GREEDY, "greedy (model-based reference)", "scripted", "greedy", seeds="one"),
    RunSpec.at(RANDOM, "random valid actions", "scripted", "random"),
    RunSpec.at(SDQN_CHANNEL_PAPER, "NOMA, channel='paper'", "train", "sdqn", env_kwargs=PAPER_CHANNEL),
    RunSpec.at(SDQN_OMA_CHANNEL_PAPER, "OMA, channel='paper'", "train", "sdqn_oma", env_kwargs=PAPER_CHANNEL),
    RunSpec.at(OUTAGE, "worst-user outage", "outage", "outage", seeds="one"),
    *_f4_specs(),
    RunSpec.at(
        SDQN_USER_OFFSETS,
        "SDQN-3D, users' offsets in the state",
        "train",
        "sdqn",
        env_kwargs=USER_OFFSETS,
        seeds="diagnostic",
    ),
    RunSpec.at(
        SDQN_NO_FADING, "SDQN-3D, no fading", "train", "sdqn", env_kwargs=NO_FADING, seeds="diagnostic"
    ),
    # The easiest case, greedy's own problem: one-step reward (γ = 0), mean channel, users located.
    RunSpec.at(
        SDQN_BANDIT,
        "SDQN-3D, γ = 0, no fading, users' offsets",
        "train",
        "sdqn",
        params={"gamma": 0.0},
        env_kwargs={**NO_FADING, **USER_OFFSETS},
        seeds="diagnostic",
    ),
    RunSpec.at(
        GREEDY_NO_FADING, "greedy, no fading", "scripted", "greedy", env_kwargs=NO_FADING, seeds="one"
    ),
    *_ladder_specs(),
    *_f7_specs(),
)
_GENERALIZATION_SPECS: dict[str, RunSpec] = {spec.key: spec for spec in _GENERALIZATION_RUNS}


def _keys_of(figure: str) -> tuple[str, ...]:
    """The generalization-regime runs owned by ``figure`` (their key starts with it), in table order."""
    return tuple(s.key for s in _GENERALIZATION_RUNS if s.figure == figure)


# ---------------------------------------------------------------------- the runs each figure reads
F1_KEYS = (SDQN, SDQN_OMA, SDQN_LR_HIGH, SDQN_OMA_LR_HIGH)
F3_KEYS = (SDQN, SDQN_NORECLUSTER, MUTUAL)
F5_LEARNED = (DQN, SDQN2D, MUTUAL, SDQN_NOMASK, SDQN, MASKPPO)
F5_REFERENCES = (CIRCULAR, GREEDY, RANDOM)
F7_LEARNED = (
    SDQN, MASKPPO, SDQN_PLUS, SDQN_PLUS_V1,
    *(sdqn_plus_key(n) for n in (*SDQN_PLUS_NEXT, *SDQN_PLUS_CANDIDATES)),
)  # fmt: skip
F7_REFERENCES = (CIRCULAR, RANDOM, GREEDY)
F7_REMOVALS = tuple(sdqn_plus_key(name) for name in SDQN_PLUS_REMOVALS)
"""SDQN+ with one ingredient removed (:data:`SDQN_PLUS_REMOVALS`), in table order."""
F7_ABLATIONS = tuple(key for key in _keys_of("F7") if key != SDQN_PLUS and key not in F7_REMOVALS)
"""SDQN+'s earlier configurations, SDQN+ v1, v1 with one ingredient replaced or removed: table order."""

_GENERALIZATION_FIGURE_RUNS: dict[str, tuple[str, ...]] = {
    "F1": F1_KEYS,
    "F2": (SDQN,),
    "F3": F3_KEYS,
    "F4": (*F4_DEFAULT_KEYS.values(), *_keys_of("F4")),
    "F5": (CIRCULAR, DQN, SDQN2D, MUTUAL, SDQN_NOMASK, SDQN, MASKPPO, GREEDY, RANDOM),
    "F6": (OUTAGE,),
    "D1": (SDQN, SDQN_USER_OFFSETS, SDQN_NO_FADING, GREEDY_NO_FADING, SDQN_BANDIT),
    "L": (*_keys_of("L"), SDQN_PLUS, SDQN_PLUS_V1, GREEDY),
    "F7": (*_keys_of("F7"), SDQN, MASKPPO, GREEDY, CIRCULAR, RANDOM),
    "T1": (
        SDQN,
        SDQN_OMA,
        SDQN_LR_HIGH,
        SDQN_OMA_LR_HIGH,
        SDQN_NORECLUSTER,
        MUTUAL,
        DQN,
        SDQN_CHANNEL_PAPER,
        SDQN_OMA_CHANNEL_PAPER,
        OUTAGE,
    ),
}
"""The runs each figure of the generalization regime reads (T1 and the diagnostic D1 included)."""


def _paper_regime_spec(spec: RunSpec) -> RunSpec:
    """``spec`` in the paper regime; a scripted reference runs once per seed (each seed is a scenario)."""
    seeds = "main" if spec.kind == "scripted" else spec.seeds
    variant = split_key(in_regime(spec.key, PAPER_REGIME))[1]
    return dataclasses.replace(spec, variant=variant, seeds=seeds, regime=PAPER_REGIME)


_PAPER_REGIME_FIGURE_RUNS: dict[str, tuple[str, ...]] = {
    figure_id(f, PAPER_REGIME): tuple(
        in_regime(key, PAPER_REGIME)
        for key in _GENERALIZATION_FIGURE_RUNS[f]
        if _GENERALIZATION_SPECS[key].kind != "outage"  # F6's simulation has no scenario: C12 reads it as is
    )
    for f in REGIME_FIGURES
}
_PAPER_REGIME_FIGURE_RUNS[figure_id("F7", PAPER_REGIME)] = tuple(
    in_regime(k, PAPER_REGIME) for k in (SDQN_PLUS, GREEDY)
)
"""SDQN+ in the paper regime (its goal there: ≥ 0.9 × greedy, MODEL.md §14), beside greedy on the same
scenarios; a run group without a figure of its own: the report reads it in "The regimes side by side"."""
RUNS: tuple[RunSpec, ...] = (
    *_GENERALIZATION_RUNS,
    *(
        _paper_regime_spec(_GENERALIZATION_SPECS[base_key(key)])
        for key in dict.fromkeys(k for keys in _PAPER_REGIME_FIGURE_RUNS.values() for k in keys)
    ),
)
"""Every run: the generalization regime's table, then those of F1, F2, F3, F5 and T1 in the paper regime."""
SPECS: dict[str, RunSpec] = {spec.key: spec for spec in RUNS}
FIGURE_RUNS: dict[str, tuple[str, ...]] = {**_GENERALIZATION_FIGURE_RUNS, **_PAPER_REGIME_FIGURE_RUNS}
"""The runs each figure reads (the tables T1 / T1_paper and the diagnostic D1 included); the order is the
report's. ``<figure>_paper`` is the figure in the paper regime."""
FIGURES = tuple(FIGURE_RUNS)
REQUIRED_SEEDS = {"F1": 5, "F3": 5, "F5": 5, "T1": 5, "F4": 3, "F7": 5}
REQUIRED_SEEDS |= {figure_id(f, PAPER_REGIME): REQUIRED_SEEDS[f] for f in ("F1", "F3", "F5", "T1", "F7")}
"""The issue's minimum seeds at the paper's budget; fewer is reported as such."""
REQUIRED_RUNS: dict[str, tuple[str, ...]] = {"F7": (SDQN_PLUS, *F7_REMOVALS, *F7_REFERENCES, SDQN, MASKPPO)}
"""The runs a figure's seed requirement applies to, where not all its runs (default: all of them). F7's
are SDQN+, its removals (the ablation table) and the curves beside them; SDQN+'s earlier configurations
and v1's ablations were one- to three-seed steps of the search, kept as measured."""


def regime_keys(keys: tuple[str, ...], regime: str) -> tuple[str, ...]:
    """``keys`` (generalization-regime run keys) in ``regime``."""
    return tuple(in_regime(key, regime) for key in keys)


PLOTS = (
    "F1",
    "F2",
    "F3",
    "F4",
    "F5",
    "F6",
    "F7",
    *(figure_id(f, PAPER_REGIME) for f in ("F1", "F2", "F3", "F5")),
)
"""The figures drawn as ``<id>.png``, each with its data in ``<id>.csv``."""
TABLES = ("T1", figure_id("T1", PAPER_REGIME))
"""The claims tables, ``<id>.md`` and ``<id>.csv``: one per regime."""
_CI = ("ci_low", "ci_high")
CSV_COLUMNS: dict[str, tuple[str, ...]] = {
    "F1": ("episode", "n_seeds", "mean", *_CI, "variant", "label", "interval_over"),
    "F2": ("checkpoint_episode", "t_s", "kind", "index", "x_m", "y_m", "z_m", "serving"),
    "F3": ("t_s", "n_seeds", "mean", *_CI, "variant", "label"),
    "F4": (
        "n_uavs",
        "n_users",
        "max_user_speed_mps",
        "max_tx_power_dbm",
        "n_seeds",
        "mean",
        *_CI,
        "policy",
        "interval_over",
    ),
    "F5": ("episode", "n_seeds", "mean", *_CI, "variant", "label", "interval_over"),
    "F7": ("episode", "n_seeds", "mean", *_CI, "variant", "label", "interval_over"),
    "F6": (
        "access",
        "split_ratio",
        "cluster_size",
        "n_draws",
        "mean_outage",
        "min_outage",
        "max_outage",
        *_CI,
    ),
    "T1": (
        "id",
        "claim",
        "paper",
        "measured",
        *_CI,
        "verdict",
        "paper_in_ci",
        "n_a",
        "n_b",
        "paired_measured",
        "paired_ci_low",
        "paired_ci_high",
        "n_paired",
        "paired_a_above",
        "paired_reading",
    ),
}
CSV_COLUMNS.update({figure_id(f, PAPER_REGIME): CSV_COLUMNS[f] for f in REGIME_FIGURES})
"""The columns every figure's CSV (and T1's) has at least: what the figures write and the check requires."""


# ---------------------------------------------------------------------- T1: the claims
@dataclass(frozen=True)
class Claim:
    """One row of T1 (MODEL.md §11).

    :param kind: ``"ratio"`` (relative difference of per-seed means, a vs b), ``"equivalence"`` (no change),
        ``"at_most"`` (a quantity bounded by ``bound``) or ``"slope"`` (F6's outage trend).
    :param metric: per-seed number: ``final``, ``convergence``, ``first_interval``, ``train_wall``, ``early``.
    :param sign: the paper's direction (+1: a above b).
    """

    id: str
    claim: str
    paper: str
    paper_value: float | None
    kind: str
    metric: str = "final"
    a: str = ""
    b: str = ""
    sign: int = 1
    bound: float | None = None
    source: str = ""
    sensitivity: bool = False


CLAIMS: tuple[Claim, ...] = (
    Claim("C1", "SDQN vs independent DQN: throughput", "+20 %", 0.20, "ratio", "final", SDQN, DQN,
          source="F5"),
    Claim("C2", "SDQN vs independent DQN: training time (episodes to converge)", "−10 %", -0.10, "ratio",
          "convergence", SDQN, DQN, sign=-1, source="F5"),
    Claim("C3", "SDQN vs independent DQN: training time (wall clock per run)", "−10 %", -0.10, "ratio",
          "train_wall", SDQN, DQN, sign=-1, source="meta"),
    Claim("C4", "SDQN vs mutual learning: throughput", "+9 %", 0.09, "ratio", "final", SDQN, MUTUAL,
          source="F5"),
    Claim("C5", "mutual vs SDQN: sum rate in the first clustering interval (t < 60 s)", "+10 %", 0.10,
          "ratio",
          "first_interval", MUTUAL, SDQN, source="F3"),
    Claim("C6", "SDQN vs mutual: episodes to converge (SDQN 26 % slower)", "+26 %", 0.26, "ratio",
          "convergence", SDQN, MUTUAL, source="F5"),
    Claim("C7", "NOMA vs OMA, lr 1e-3: throughput", "+13 %", 0.13, "ratio", "final", SDQN, SDQN_OMA,
          source="F1"),
    Claim("C8", "NOMA vs OMA, lr 1e-2: throughput", "> 0", None, "ratio", "final", SDQN_LR_HIGH,
          SDQN_OMA_LR_HIGH, source="F1"),
    Claim("C9", "dynamic re-clustering vs none: throughput", "+27 %", 0.27, "ratio", "final", SDQN,
          SDQN_NORECLUSTER, source="F3"),
    Claim("C10", "no learning in the first ~50 episodes (SDQN, episode 50 vs the first evaluation)", "≈ 0",
          0.0,
          "equivalence", "early", SDQN, source="F1"),
    Claim("C11", "SDQN converged by ~250 episodes (episodes to converge)", "≤ 250", 250.0, "at_most",
          "convergence", SDQN, bound=250.0, source="F1"),
    Claim("C12", "worst-user outage grows with NOMA cluster size (slope, ρ = 0.5)", "> 0", None, "slope",
          source="F6"),  # reads OUTAGE's draws, not per-seed values: no a/b groups
    Claim("S1", "sensitivity, channel='paper': NOMA vs OMA, lr 1e-3", "+13 %", 0.13, "ratio", "final",
          SDQN_CHANNEL_PAPER, SDQN_OMA_CHANNEL_PAPER, source="T1", sensitivity=True),
)  # fmt: skip


def claim_in_regime(claim: Claim, regime: str) -> Claim:
    """``claim`` measured on ``regime``'s runs (C12 reads F6's simulation, which has no scenario)."""
    return dataclasses.replace(
        claim,
        a=in_regime(claim.a, regime) if claim.a else "",
        b=in_regime(claim.b, regime) if claim.b else "",
    )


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
    from experiments.evaluation import EVAL_SETS  # lazy: the evaluation imports the simulator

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


def budget_text(budget: Mapping[str, Any] | None) -> str:
    """One line naming a campaign budget (a :meth:`Budget.as_dict`: episodes, episode length, evaluation)."""
    if budget is None:
        return "no finished runs"
    duration = budget.get("env_kwargs", {}).get("duration_s", 180.0)
    return (
        f"budget '{budget['name']}': {budget['episodes']} training episodes of {duration:g} s, an evaluation "
        f"every {budget['eval_every']} episodes on the {budget['n_eval_episodes']} fixed evaluation episodes"
    )
