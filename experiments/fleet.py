"""SDQN+ on a large fleet: one training run at a scenario preset, its curve against greedy and circular.

``python -m experiments.fleet --episodes 100`` trains ``zoo_configs/fleet/sdqn_plus_fleet10.yml`` (README
"Large fleets": preset ``fleet_10_50``, U = 10 UAVs, K = 50 users) through ``sb3_sdqn.train.run``, the
function the campaign's worker calls; saves a checkpoint every ``--eval-every`` episodes; evaluates each
checkpoint on the first ``--eval-episodes`` evaluation episodes (MODEL.md §12: a fresh env per episode,
deterministic actions); plays greedy and circular on the same episodes; and writes
``<docs>/figures/<preset>.csv``, ``.png`` and ``.json`` (the command, the configuration, the wall times),
which docs/RESULTS.md shows ("Large fleets").

Why not a campaign figure: a campaign has one budget for all its runs (300 episodes, 20 evaluation
episodes every 10). At (10, 50) that is several hours on this machine; issue 14 asks for the run that
finishes in about an hour, so this run has its own, smaller budget, printed with its result.

The run lives in ``<results>/fleet/<preset>/sdqn_plus/seed<seed>/`` (``spec.json``, rl-zoo3's ``logs/``,
``eval.csv``). It resumes: a finished training with the same ``spec.json`` is evaluated, not retrained;
a different one is refused unless ``--force``. There is no ``DONE`` file, so the campaign's report never
mixes it with the (3, 6) runs.
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments import stats
from experiments.campaign import check_trained_env, checkpoint_zips
from experiments.evaluation import EVAL_SEEDS, evaluate, load_model
from experiments.launch import checkpoint_args, train_command, turns_per_episode
from experiments.registry import ENV_ID, ROOT
from experiments.results import LOGS, write_csv

CONF_FILE = Path("zoo_configs") / "fleet" / "sdqn_plus_fleet10.yml"
"""The fleet's SDQN+ config (relative to the repository, as the campaign's ``conf_file``)."""
ALGO = "sdqn_plus"
REFERENCES = ("greedy", "circular")
CSV_HEADER = ("policy", "episode", "n_episodes", "mean", "ci_low", "ci_high", "interval_over")


def fleet_env_kwargs(conf_file: Path = CONF_FILE) -> dict[str, Any]:
    """The ``env_kwargs`` of the fleet config (its ``base`` resolved), the env of training and evaluation."""
    from sb3_sdqn.zoo import read_config

    return dict(read_config(ROOT / conf_file, ENV_ID).get("env_kwargs") or {})


def check_args(episodes: int, eval_every: int, eval_episodes: int, seed: int, overrides: Any) -> None:
    """Every argument, before anything is trained or written (one ``ValueError`` naming the field)."""
    for name, value, low in (("episodes", episodes, 1), ("eval_every", eval_every, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name}={value!r} is invalid: expected an integer ≥ {low}")
    if eval_every > episodes:
        raise ValueError(f"eval_every={eval_every!r} is invalid: expected at most episodes={episodes}")
    if isinstance(eval_episodes, bool) or not isinstance(eval_episodes, int):
        raise ValueError(f"eval_episodes={eval_episodes!r} is invalid: expected an integer")
    if not 2 <= eval_episodes <= len(EVAL_SEEDS):
        raise ValueError(f"eval_episodes={eval_episodes!r} is invalid: expected 2..{len(EVAL_SEEDS)}")
    for name, value in overrides.items():
        if not isinstance(value, Mapping):
            raise ValueError(f"{name}={value!r} is invalid: expected a JSON object")


def make_spec(
    episodes: int,
    eval_every: int,
    seed: int,
    params: Mapping[str, Any],
    env_kwargs: Mapping[str, Any],
    folder: Path,
) -> dict[str, Any]:
    """The run's ``spec.json``: ``train`` holds the keyword arguments of ``sb3_sdqn.train.run``.

    :param params: hyperparameters over the config's (rl-zoo3 ``-params``).
    :param env_kwargs: env settings over the config's, key by key (a test's shorter episode).
    """
    from envs.uav_noma.config import ScenarioConfig
    from sb3_sdqn.train import RunConfig
    from sb3_sdqn.zoo import merge_env_kwargs

    env = merge_env_kwargs(fleet_env_kwargs(), env_kwargs)
    folder = Path(folder)
    if folder.is_absolute() and folder.is_relative_to(ROOT):  # a clone's spec is the same anywhere
        folder = folder.relative_to(ROOT)
    ScenarioConfig.from_mapping(env)  # a bad env setting fails here, before anything is written
    turns = turns_per_episode(env)
    train = {
        "algo": ALGO, "env_id": ENV_ID, "gym_packages": ["envs"], "conf_file": str(CONF_FILE),
        "log_folder": str(folder / LOGS), "seed": seed, "n_timesteps": episodes * turns,
        "extra_args": checkpoint_args(eval_every * turns),
        "env_kwargs": dict(env_kwargs), "hyperparams": dict(params),
    }  # fmt: skip
    return {
        "episodes": episodes,
        "eval_every": eval_every,
        "turns_per_episode": turns,
        "env_kwargs": env,
        "train": train,
        "train_command": train_command(RunConfig(**train).argv()),
    }


def run_folder(results: Path, preset: str, seed: int) -> Path:
    """Where the run of ``preset`` and training seed ``seed`` lives."""
    return Path(results) / "fleet" / preset / ALGO / f"seed{seed}"


def plan(
    episodes: int,
    eval_every: int = 10,
    eval_episodes: int = 10,
    seed: int = 0,
    params: Mapping[str, Any] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    results: Path = ROOT / "results",
    force: bool = False,
) -> tuple[Path, dict[str, Any]]:
    """The run's folder and spec, every input checked (``ValueError``) before anything is written."""
    params = {} if params is None else params
    env_kwargs = {} if env_kwargs is None else env_kwargs
    check_args(episodes, eval_every, eval_episodes, seed, {"params": params, "env_kwargs": env_kwargs})
    preset = {**fleet_env_kwargs(), **env_kwargs}["preset"]
    folder = run_folder(results, preset, seed)
    spec = make_spec(episodes, eval_every, seed, params, env_kwargs, folder)
    spec_path = folder / "spec.json"
    stored = json.loads(spec_path.read_text()) if spec_path.is_file() else None
    if stored is not None and not force and stored != json.loads(json.dumps(spec)):
        raise ValueError(
            f"{spec_path} is another run's: expected the same episodes, eval_every, seed, params, env_kwargs "
            "and config (--force retrains, or give another --results)"
        )
    return folder, spec


def train(folder: Path, spec: Mapping[str, Any], force: bool) -> float | None:
    """Train the run (:func:`plan` checked ``spec``) unless its final model is there; the wall time (s)."""
    from sb3_sdqn.train import run

    finished = any(folder.glob(f"{LOGS}/{ALGO}/{ENV_ID}_*/{ENV_ID}.zip"))
    if finished and (folder / "spec.json").is_file() and not force:
        return None
    if folder.exists():
        shutil.rmtree(folder)  # an unfinished or replaced run: start over, never mix two
    folder.mkdir(parents=True)
    (folder / "spec.json").write_text(json.dumps(spec, indent=2) + "\n")
    started = time.time()
    run(**{**spec["train"], "log_folder": str(ROOT / spec["train"]["log_folder"])})  # ROOT / abs = abs
    return time.time() - started


def evaluate_run(spec: Mapping[str, Any], n_episodes: int) -> list[list[Any]]:
    """Each checkpoint of the run on the first ``n_episodes`` evaluation episodes: CSV rows."""
    log_folder = ROOT / spec["train"]["log_folder"]
    check_trained_env(log_folder, ALGO, spec["env_kwargs"])
    points = checkpoint_zips(log_folder, ALGO, spec["turns_per_episode"], spec["episodes"])
    rows = []
    for episode, path in points.items():
        result = evaluate(load_model(path, ALGO), spec["env_kwargs"], n_episodes, seeds=EVAL_SEEDS)
        rows.append(_row("sdqn_plus", episode, result.throughput_mb))
        print(f"  episode {episode:g}: {result.throughput_mb.mean():.3f} Mb", flush=True)
    return rows


def _row(policy: str, episode: float, throughput_mb: np.ndarray) -> list[Any]:
    estimate = stats.mean_ci(throughput_mb)
    return [policy, episode, len(throughput_mb), estimate.value, estimate.low, estimate.high, "episodes"]


def plot(rows: Sequence[Sequence[Any]], meta: Mapping[str, Any], path: Path) -> None:
    """The learning curve of the fleet's SDQN+ (mean and CI over episodes) against the references."""
    import pandas as pd

    from experiments.figures import _figure, _plot_band, _save

    table = pd.DataFrame(list(rows), columns=list(CSV_HEADER))
    fig, ax = _figure()
    curve = table[table.policy == "sdqn_plus"]
    _plot_band(ax, curve.episode, curve.reset_index(drop=True), "SDQN+ (1 training seed)", marker="o")
    for policy, style in zip(REFERENCES, ("--", ":"), strict=True):
        (mean,) = table[table.policy == policy]["mean"]
        ax.axhline(mean, ls=style, color="0.3" if policy == "greedy" else "0.6", label=policy)
    ax.set_xlabel("training episode")
    ax.set_ylabel("throughput per episode (Mb)")
    ax.set_title(f"SDQN+ at U = {meta['n_uavs']}, K = {meta['n_users']} (preset {meta['preset']})")
    ax.set_ylim(bottom=0)
    ax.legend(loc="best", fontsize=8)
    footer = (
        f"{meta['episodes']} training episodes of {meta['turns_per_episode']} turns, evaluation every "
        f"{meta['eval_every']} episodes on the first {meta['n_eval_episodes']} evaluation episodes; band: "
        "95 % bootstrap CI over those episodes (one training seed)."
    )
    _save(fig, path, footer)


def run_fleet(
    folder: Path,
    spec: Mapping[str, Any],
    eval_episodes: int = 10,
    docs: Path = ROOT / "docs",
    force: bool = False,
    command: str = "",
) -> dict[str, Any]:
    """Train (or reuse) the run :func:`plan` made, evaluate it and the references, write the figure.

    :returns: the ``<docs>/figures/<preset>.json`` record.
    """
    from envs.uav_noma.config import ScenarioConfig

    train_wall_s = train(folder, spec, force)
    started = time.time()
    rows = evaluate_run(spec, eval_episodes)
    for policy in REFERENCES:
        result = evaluate(policy, spec["env_kwargs"], eval_episodes, seeds=EVAL_SEEDS)
        rows.append(_row(policy, 0, result.throughput_mb))
        print(f"  {policy}: {result.throughput_mb.mean():.3f} Mb", flush=True)
    write_csv(folder / "eval.csv", CSV_HEADER, rows)
    cfg = ScenarioConfig.from_mapping(spec["env_kwargs"])
    preset = spec["env_kwargs"]["preset"]
    out = Path(docs) / "figures"
    out.mkdir(parents=True, exist_ok=True)
    meta_path = out / f"{preset}.json"
    if train_wall_s is None and meta_path.is_file():  # training reused: keep the wall time it took
        train_wall_s = json.loads(meta_path.read_text()).get("train_wall_s")
    meta = {
        "preset": preset, "n_uavs": cfg.n_uavs, "n_users": cfg.n_users, "seed": spec["train"]["seed"],
        "episodes": spec["episodes"], "eval_every": spec["eval_every"], "n_eval_episodes": eval_episodes,
        "turns_per_episode": spec["turns_per_episode"], "params": spec["train"]["hyperparams"],
        "env_kwargs": spec["train"]["env_kwargs"], "conf_file": str(CONF_FILE), "command": command,
        "train_command": spec["train_command"],
        "train_wall_s": None if train_wall_s is None else round(train_wall_s),
        "eval_wall_s": round(time.time() - started),
    }  # fmt: skip
    write_csv(out / f"{preset}.csv", CSV_HEADER, rows)
    plot(rows, meta, out / f"{preset}.png")
    meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    return meta


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m experiments.fleet", description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=100, help="training episodes (default 100)")
    parser.add_argument("--eval-every", type=int, default=10, help="episodes per checkpoint (default 10)")
    parser.add_argument("--eval-episodes", type=int, default=10, help="evaluation episodes (default 10)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--params", default="{}", help="JSON: hyperparameters over the config's")
    parser.add_argument("--env-kwargs", default="{}", help="JSON: env settings over the config's")
    parser.add_argument("--results", type=Path, default=ROOT / "results")
    parser.add_argument("--docs", type=Path, default=ROOT / "docs")
    parser.add_argument("--force", action="store_true", help="retrain even if a finished run is there")
    args = parser.parse_args(argv)
    overrides = {}
    for name in ("params", "env_kwargs"):
        text = getattr(args, name)
        try:
            overrides[name] = json.loads(text)
        except json.JSONDecodeError as e:
            parser.error(f"{name}={text!r} is invalid: expected JSON ({e})")
    try:
        folder, spec = plan(
            args.episodes, args.eval_every, args.eval_episodes, args.seed, overrides["params"],
            overrides["env_kwargs"], args.results, args.force,
        )  # fmt: skip
    except ValueError as e:
        parser.error(str(e))
    command = "python -m experiments.fleet " + " ".join(
        shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv)
    )
    meta = run_fleet(folder, spec, args.eval_episodes, args.docs, args.force, command)
    print(json.dumps(meta, indent=2))


if __name__ == "__main__":
    main()
