"""How a campaign run trains: its env, its ``python -m sb3_sdqn.train`` arguments and its ``spec.json``.

Training goes through ``sb3_sdqn.train.run`` (the function ``make train`` / ``python -m sb3_sdqn.train``
call) with dicts: :func:`make_spec_json` stores its keyword arguments (``train``) with the equivalent
command line in the run's ``spec.json``; the campaign's worker executes the first, the report quotes the
second. There is no second training loop.

This module holds only that translation (a :class:`~experiments.registry.RunSpec` and a
:class:`~experiments.registry.Budget` into arguments): the campaign (:mod:`experiments.campaign`) runs
them, and the report (:mod:`experiments.report`) prints :func:`train_command` without importing the job
runner.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from experiments.registry import ENV_ID, GENERALIZATION, Budget, RunSpec
from experiments.results import Run


def _zoo_section(algo: str) -> dict[str, Any]:
    """The section of ``zoo_configs/<algo>.yml`` for the env, its ``base`` resolved, as training reads it."""
    from sb3_sdqn.zoo import config_path, read_config

    return read_config(config_path(algo), ENV_ID)


def _json_values(value: Any) -> Any:
    """``value`` as ``meta.json`` reads it back (tuples as lists)."""
    return json.loads(json.dumps(value))


def zoo_env_kwargs(algo: str) -> dict[str, Any]:
    """The ``env_kwargs`` of ``zoo_configs/<algo>.yml`` (its ``base`` resolved, as training reads it)."""
    return dict(_zoo_section(algo).get("env_kwargs") or {})


def variant_env_kwargs(spec: RunSpec, seed: int | None) -> dict[str, Any]:
    """The variant's env overrides for training seed ``seed``, its regime's included (MODEL.md §13).

    A paper-regime run adds ``scenario_seed`` (:func:`experiments.registry.regime_env_kwargs`), so it
    needs its seed; a generalization-regime run's overrides do not depend on it.
    """
    if seed is None and spec.regime != GENERALIZATION:
        raise ValueError(f"seed=None is invalid for {spec.key} (regime {spec.regime!r}): expected its seed")
    return spec.seed_env_kwargs(seed)


def run_env_kwargs(spec: RunSpec, budget: Budget, seed: int | None = None) -> dict[str, Any]:
    """The env of a run (seed ``seed`` of ``spec``): YAML ``env_kwargs`` < budget < the variant's overrides.

    Merged by ``sb3_sdqn.zoo.merge_env_kwargs``, the function training itself merges with, so this is
    the env the run trains on (the worker compares them after training) and every evaluation env's.
    """
    from sb3_sdqn.zoo import merge_env_kwargs

    base = zoo_env_kwargs(spec.algo) if spec.kind == "train" else {}
    return merge_env_kwargs(base, budget.env_kwargs, variant_env_kwargs(spec, seed))


def run_scenario(env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Every field of the run's resolved ``ScenarioConfig`` (defaults filled in), as JSON values.

    Recorded in ``spec.json``/``meta.json``: a run's ``env_kwargs`` name only what it overrides, so a
    later change of a default would leave its results stale unseen (the campaign compares the two).
    """
    import dataclasses

    from envs.uav_noma.config import ScenarioConfig

    return _json_values(dataclasses.asdict(ScenarioConfig.from_mapping(env_kwargs)))


HYPERPARAMETERS_LEFT_OUT = ("env_kwargs", "n_timesteps")
"""YAML keys a run's recorded hyperparameters leave out: the scenario (recorded apart) and the length
(the budget's ``--n-timesteps`` replaces it)."""


def run_hyperparameters(spec: RunSpec, budget: Budget) -> dict[str, Any] | None:
    """The hyperparameters a training run trains with, as JSON values; ``None`` for a scripted run.

    Its YAML section (``zoo_configs/<algo>.yml``, ``base`` resolved, as training reads it) without
    :data:`HYPERPARAMETERS_LEFT_OUT`, then the budget's and the variant's overrides. Recorded in
    ``spec.json``/``meta.json`` beside the scenario: training reads the YAML when it starts, so a later
    edit would leave the run's results stale unseen (the campaign compares the two).
    """
    if spec.kind != "train":
        return None
    kept = {k: v for k, v in _zoo_section(spec.algo).items() if k not in HYPERPARAMETERS_LEFT_OUT}
    return _json_values({**kept, **budget.params.get(spec.algo, {}), **spec.params})


def turns_per_episode(env_kwargs: Mapping[str, Any]) -> int:
    """T/Δt time steps × U turns (MODEL.md §2)."""
    from envs.uav_noma.config import ScenarioConfig

    cfg = ScenarioConfig.from_mapping(env_kwargs)
    return cfg.n_steps * cfg.n_uavs


def checkpoint_args(save_every_turns: int) -> list[str]:
    """The rl-zoo3 flags of a training that is evaluated afterwards on its checkpoints.

    No rl-zoo3 evaluation (the fixed evaluation episodes follow, MODEL.md §12), a checkpoint every
    ``save_every_turns`` turns, CPU, one torch thread.
    """
    return [
        "--eval-freq", "-1", "--save-freq", str(save_every_turns), "--device", "cpu", "--num-threads", "1"
    ]  # fmt: skip


def train_kwargs(run: Run, budget: Budget, log_folder: Path) -> dict[str, Any]:
    """The keyword arguments of ``sb3_sdqn.train.run`` for ``run`` (stored in ``spec.json`` as ``train``).

    Dicts, not ``key:repr`` strings: the worker passes them to ``run`` as they are. The env overrides are
    the budget's and the variant's (a paper-regime run's ``scenario_seed`` included); ``run`` merges them
    over the YAML's ``env_kwargs`` key by key.
    """
    from sb3_sdqn.zoo import merge_env_kwargs

    spec = run.spec
    turns = turns_per_episode(run_env_kwargs(spec, budget, run.seed))
    return {
        "algo": spec.algo, "env_id": ENV_ID, "gym_packages": ["envs"],
        "conf_file": str(Path("zoo_configs") / f"{spec.algo}.yml"),
        "log_folder": str(log_folder), "seed": run.seed,
        "n_timesteps": budget.episodes * turns,
        "extra_args": checkpoint_args(budget.eval_every * turns),
        "env_kwargs": merge_env_kwargs(budget.env_kwargs, variant_env_kwargs(spec, run.seed)),
        "hyperparams": {**budget.params.get(spec.algo, {}), **spec.params},
    }  # fmt: skip


def train_argv(run: Run, budget: Budget, log_folder: Path) -> list[str]:
    """The ``python -m sb3_sdqn.train`` arguments equivalent to :func:`train_kwargs` (in ``spec.json``)."""
    from sb3_sdqn.train import RunConfig

    return RunConfig(**train_kwargs(run, budget, log_folder)).argv()


def make_spec_json(run: Run, budget: Budget, results: Path) -> dict[str, Any]:
    folder = run.folder(results)
    spec = run.spec
    env_kwargs = run_env_kwargs(spec, budget, run.seed)
    data: dict[str, Any] = {
        "figure": spec.figure,
        "variant": spec.variant,
        "label": spec.label,
        "kind": spec.kind,
        "algo": spec.algo,
        "seed": run.seed,
        "regime": spec.regime,
        "params": dict(spec.params),
        "env_kwargs": env_kwargs,
        "scenario": run_scenario(env_kwargs),
        "eval_points": spec.eval_points,
        "record_f2": spec.record_f2,
        "budget": budget.as_dict(),
        "turns_per_episode": turns_per_episode(env_kwargs),
    }
    if spec.kind == "train":
        data["hyperparameters"] = run_hyperparameters(spec, budget)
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
