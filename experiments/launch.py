"""How a campaign run trains: its env, its ``python -m sb3_sdqn.train`` arguments and its ``spec.json``.

Training goes through ``sb3_sdqn.train.main`` (what ``make train`` / ``python -m sb3_sdqn.train`` run)
with rl-zoo3's own flags; :func:`make_spec_json` stores them with the equivalent command line in the
run's ``spec.json``, which the campaign's worker executes and the report quotes. There is no second
training loop.

This module holds only that translation (a :class:`~experiments.registry.RunSpec` and a
:class:`~experiments.registry.Budget` into arguments): the campaign (:mod:`experiments.campaign`) runs
them, and the report (:mod:`experiments.report`) prints :func:`train_command` without importing the job
runner.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from experiments.registry import ENV_ID, Budget, RunSpec
from experiments.results import Run


def zoo_env_kwargs(algo: str) -> dict[str, Any]:
    """The ``env_kwargs`` of ``zoo_configs/<algo>.yml``."""
    from sb3_sdqn.zoo import config_path

    with open(config_path(algo)) as file:
        config = yaml.safe_load(file)
    return dict(config[ENV_ID].get("env_kwargs") or {})


def run_env_kwargs(spec: RunSpec, budget: Budget) -> dict[str, Any]:
    """The env of a run: YAML ``env_kwargs`` < budget < the variant's overrides.

    Why merged here: rl-zoo3's ``--env-kwargs`` *replaces* the YAML's ``env_kwargs`` (it does not merge),
    so passing only the overrides would silently drop e.g. ``mutual``'s ``equal_clusters: true``.
    """
    base = zoo_env_kwargs(spec.algo) if spec.kind == "train" else {}
    return {**base, **budget.env_kwargs, **spec.env_kwargs}


def turns_per_episode(env_kwargs: Mapping[str, Any]) -> int:
    """T/Δt time steps × U turns (MODEL.md §2)."""
    from envs.uav_noma.config import ScenarioConfig

    cfg = ScenarioConfig.from_mapping(env_kwargs)
    return cfg.n_steps * cfg.n_uavs


def _store_dict(values: Mapping[str, Any]) -> list[str]:
    """rl-zoo3's ``key:<python expression>`` syntax."""
    return [f"{key}:{value!r}" for key, value in values.items()]


def train_argv(run: Run, budget: Budget, log_folder: Path) -> list[str]:
    """The arguments of ``python -m sb3_sdqn.train`` for ``run`` (also stored in ``spec.json``)."""
    spec = run.spec
    env_kwargs = run_env_kwargs(spec, budget)
    turns = turns_per_episode(env_kwargs)
    params = {**budget.params.get(spec.algo, {}), **spec.params}
    argv = [
        "--algo", spec.algo, "--env", ENV_ID, "--gym-packages", "envs",
        "--conf-file", str(Path("zoo_configs") / f"{spec.algo}.yml"),
        "-f", str(log_folder), "--seed", str(run.seed),
        "--n-timesteps", str(budget.episodes * turns),
        "--eval-freq", "-1",  # evaluation follows, on the fixed evaluation seeds (MODEL.md §12)
        "--save-freq", str(budget.eval_every * turns),
        "--device", "cpu", "--num-threads", "1",
    ]  # fmt: skip
    if env_kwargs:
        argv += ["--env-kwargs", *_store_dict(env_kwargs)]
    if params:
        argv += ["-params", *_store_dict(params)]
    return argv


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
        data["train_argv"] = train_argv(run, budget, folder / "logs")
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
