"""A quick SDQN+ probe on the VALIDATION episodes: how to choose ingredients without the evaluation ones.

``python -m experiments.probe NAME TURNS SEED '{"env": {...}, "policy_kwargs": {...}, ...}'`` trains
``zoo_configs/sdqn_plus.yml`` with the JSON overrides (``env`` merges into its ``env_kwargs``,
``policy_kwargs`` into its ``policy_kwargs``, the rest replaces hyperparameters) in one process, and
evaluates the model on the first 10 validation episodes (:data:`experiments.evaluation.VALIDATION_SEEDS`)
four times during training. One JSON line per probe is appended to ``results/probes/probes.jsonl``.

Why a probe beside the campaign: choosing an ingredient needs many short, cheap comparisons, and they
must never look at the evaluation episodes that the report's numbers come from (MODEL.md §14.3). A probe
is exploration: the reported results are the campaign's runs (``experiments.campaign``).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import gymnasium as gym
import torch
from rl_zoo3.exp_manager import ExperimentManager
from stable_baselines3.common.callbacks import BaseCallback

import envs  # noqa: F401  (registers UAVNoma-v0)
from experiments.evaluation import VALIDATION_SEEDS, evaluate
from experiments.registry import ENV_ID, ROOT
from sb3_sdqn import MaskedSharedDQN

N_VALIDATION = 10
BASE_ALGO = "sdqn_plus"
"""The config a probe's overrides apply to (``zoo_configs/sdqn_plus.yml``; records before 2026-12-17 without
a ``base`` field used the file now called ``sdqn_plus_v1.yml``)."""
N_POINTS = 4
OUT = ROOT / "results" / "probes" / "probes.jsonl"


def probe_config(overrides: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(hyperparameters, env_kwargs) of zoo_configs/sdqn_plus.yml with ``overrides`` merged."""
    from sb3_sdqn.zoo import config_path, read_config

    overrides = dict(overrides)
    hp = read_config(config_path(BASE_ALGO), ENV_ID)  # its ``base`` resolved, as training reads it
    for key in ("n_timesteps", "env_wrapper", "callback"):
        hp.pop(key)
    env_kwargs = {**hp.pop("env_kwargs"), **overrides.pop("env", {})}
    hp["policy_kwargs"] = {**hp["policy_kwargs"], **overrides.pop("policy_kwargs", {})}
    # rl-zoo3's own reading of schedules ("lin_5e-4"), so a probe trains what the campaign would
    return ExperimentManager._preprocess_schedules({**hp, **overrides}), env_kwargs


class _Validate(BaseCallback):
    """Evaluate on the validation episodes every ``every`` turns."""

    def __init__(self, every: int, env_kwargs: dict[str, Any], curve: list[float]) -> None:
        super().__init__()
        self.every, self.env_kwargs, self.curve = every, env_kwargs, curve

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            result = evaluate(self.model, self.env_kwargs, N_VALIDATION, seeds=VALIDATION_SEEDS)
            self.curve.append(round(float(result.throughput_mb.mean()), 3))
            print(f"at {self.num_timesteps} turns: {self.curve[-1]} Mb", flush=True)
        return True


def run_probe(name: str, turns: int, seed: int, overrides: dict[str, Any], greedy: bool = False) -> dict:
    """Train and validate one probe; return (and append to :data:`OUT`) its record."""
    torch.set_num_threads(1)
    hp, env_kwargs = probe_config(overrides)
    policy = hp.pop("policy")
    model = MaskedSharedDQN(policy, gym.make(ENV_ID, **env_kwargs), seed=seed, **hp)
    curve: list[float] = []
    started = time.time()
    model.learn(turns, callback=_Validate(turns // N_POINTS, env_kwargs, curve))
    record = {"name": name, "base": BASE_ALGO, "seed": seed, "turns": turns, "overrides": overrides}
    record["curve"] = curve
    record["wall_s"] = round(time.time() - started)
    if greedy:
        result = evaluate("greedy", env_kwargs, N_VALIDATION, seeds=VALIDATION_SEEDS)
        record["greedy"] = round(float(result.throughput_mb.mean()), 3)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with open(OUT, "a") as file:
        file.write(json.dumps(record) + "\n")
    return record


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m experiments.probe", description=__doc__.split("\n\n")[0])
    parser.add_argument("name")
    parser.add_argument("turns", type=int)
    parser.add_argument("seed", type=int)
    parser.add_argument(
        "overrides", nargs="?", default="{}", help="JSON: env, policy_kwargs, hyperparameters"
    )
    parser.add_argument("--greedy", action="store_true", help="also validate the greedy reference")
    args = parser.parse_args(argv)
    if args.turns < N_POINTS:
        parser.error(f"turns={args.turns}: expected at least {N_POINTS}")
    try:
        overrides = json.loads(args.overrides)
    except json.JSONDecodeError as e:
        parser.error(f"overrides={args.overrides!r}: not JSON ({e})")
    print(json.dumps(run_probe(args.name, args.turns, args.seed, overrides, args.greedy)))


if __name__ == "__main__":
    main()
