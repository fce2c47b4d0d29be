"""The evaluation protocol of MODEL.md §12, for trained checkpoints and scripted policies alike.

Every policy plays the same fixed evaluation episodes: a freshly made env per episode,
``env.reset(seed=s)`` for s in :data:`EVAL_SEEDS` (disjoint from the training seeds 0, 1, …),
deterministic actions, and an episode's throughput is Σ_t R(t), the last ``info["throughput_mb"]`` (Mb).

Why fresh envs for every evaluation: an env draws its street map at its *first* reset, from the reset
seed's generator (``map_seed=None``); a second ``reset(seed=s)`` of the same env skips that draw, so its
generator is one step ahead and the episode differs. A fresh env makes episode s the same every time.

The episodes of one evaluation run in lockstep: every episode has exactly T/Δt·U turns, so the
policy is asked once per turn for the whole batch (one forward pass for 20 observations).
"""

from __future__ import annotations

import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.policies import SCRIPTED_POLICIES

ENV_ID = "UAVNoma-v0"
EVAL_SEEDS: tuple[int, ...] = tuple(range(10_000, 10_020))
"""The fixed evaluation episodes (MODEL.md §12): 20 seeds, disjoint from training seeds 0..9 999."""
VALIDATION_SEEDS: tuple[int, ...] = tuple(range(20_000, 20_020))
"""Validation episodes for choosing hyperparameters and ingredients, disjoint from the evaluation
episodes the results report (tuning never sees :data:`EVAL_SEEDS`)."""
EVAL_SETS: dict[str, tuple[int, ...]] = {"evaluation": EVAL_SEEDS, "validation": VALIDATION_SEEDS}
"""Episode sets by name (a campaign budget's ``eval_set``)."""


@dataclass(frozen=True)
class EvalResult:
    """What one evaluation of one policy produced.

    :param throughput_mb: Σ_t R(t) per evaluation episode, (n_episodes,), Mb.
    :param sum_rate_kbps: R(t) per time step, (n_episodes, T/Δt), kb/s (booked after the last UAV's turn).
    :param trajectory: rows ``(t_s, kind, index, x_m, y_m, z_m, serving)`` of the first episode, one per UAV
        and user at the start of every time step (and the UAVs at t = T), or None if not recorded.
    """

    throughput_mb: np.ndarray
    sum_rate_kbps: np.ndarray
    trajectory: list[tuple[float, str, int, float, float, float, int]] | None = None


def make_eval_envs(
    env_kwargs: Mapping[str, Any], n_episodes: int, seeds: Sequence[int] = EVAL_SEEDS
) -> list[gym.Env]:
    """One ``UAVNoma-v0`` per evaluation seed, built with the run's training ``env_kwargs``."""
    if not 1 <= n_episodes <= len(seeds):
        raise ValueError(f"n_episodes={n_episodes!r} is invalid: expected 1..{len(seeds)}")
    return [gym.make(ENV_ID, **dict(env_kwargs)) for _ in range(n_episodes)]


def _stack(observations: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {key: np.stack([np.asarray(o[key]) for o in observations]) for key in observations[0]}


def _trajectory_rows(sim: Any) -> list[tuple[float, str, int, float, float, float, int]]:
    t = float(sim.t_s)
    rows = [(t, "uav", u, *map(float, xyz), u) for u, xyz in enumerate(sim.uav_xyz_m)]
    serving = sim.serving
    rows += [
        (t, "user", k, float(xy[0]), float(xy[1]), 0.0, int(serving[k])) for k, xy in enumerate(sim.user_xy_m)
    ]
    return rows


def evaluate(
    policy: Any,
    env_kwargs: Mapping[str, Any],
    n_episodes: int = len(EVAL_SEEDS),
    record_trajectory: bool = False,
    scripted_seed: int = 0,
    seeds: Sequence[int] = EVAL_SEEDS,
) -> EvalResult:
    """Play the first ``n_episodes`` evaluation episodes, each in a fresh env, deterministic actions.

    :param policy: a model (anything with SB3's ``predict`` on a batched Dict observation), the name of
        a scripted policy (``random``, ``circular``, ``greedy``), built on the fresh envs, or a callable
        that builds a policy from the list of fresh envs.
    :param env_kwargs: the run's training ``env_kwargs``.
    :param record_trajectory: also record the positions of the first episode (F2).
    :param scripted_seed: the scripted policy's own generator seed (``random`` only uses it).
    :param seeds: the episode set: :data:`EVAL_SEEDS` (reported results) or :data:`VALIDATION_SEEDS`
        (tuning); the first ``n_episodes`` are played.
    """
    eval_envs = make_eval_envs(env_kwargs, n_episodes, seeds)
    if isinstance(policy, str):
        policy = scripted_policy(policy, eval_envs, seed=scripted_seed)
    elif not hasattr(policy, "predict"):  # a factory of a policy that reads the envs (experiments.ablation)
        policy = policy(eval_envs)
    try:
        return _play(policy, eval_envs, record_trajectory, seeds)
    finally:
        for env in eval_envs:
            env.close()


def _play(
    policy: Any, eval_envs: Sequence[gym.Env], record_trajectory: bool, seeds: Sequence[int]
) -> EvalResult:
    observations = [env.reset(seed=seeds[i])[0] for i, env in enumerate(eval_envs)]
    sims = [env.unwrapped.sim for env in eval_envs]
    cfg = sims[0].cfg
    n_uavs, n_steps = cfg.n_uavs, cfg.n_steps
    throughput = np.zeros(len(eval_envs))
    sum_rate = np.zeros((len(eval_envs), n_steps))
    trajectory: list | None = [] if record_trajectory else None
    for turn in range(n_steps * n_uavs):
        if trajectory is not None and turn % n_uavs == 0:
            trajectory += _trajectory_rows(sims[0])
        actions, _ = policy.predict(_stack(observations), deterministic=True)
        actions = np.asarray(actions).reshape(len(eval_envs))
        done = np.zeros(len(eval_envs), dtype=bool)
        for i, env in enumerate(eval_envs):
            observations[i], _, terminated, truncated, info = env.step(int(actions[i]))
            done[i] = terminated or truncated
            if info["uav"] == n_uavs - 1:
                sum_rate[i, turn // n_uavs] = info["sum_rate_kbps"]
            throughput[i] = info["throughput_mb"]
        if done.any() != (turn == n_steps * n_uavs - 1) or done.any() != done.all():
            raise RuntimeError(f"evaluation episodes out of step at turn {turn}: done={done.tolist()}")
    if trajectory is not None:
        trajectory += [row for row in _trajectory_rows(sims[0]) if row[1] == "uav"]
    return EvalResult(throughput, sum_rate, trajectory)


def scripted_policy(name: str, eval_envs: Sequence[gym.Env], seed: int) -> Any:
    """A scripted reference (``random``, ``circular``, ``greedy``) acting on ``eval_envs`` in lockstep."""
    if name not in SCRIPTED_POLICIES:
        raise ValueError(f"name={name!r} is invalid: expected one of {sorted(SCRIPTED_POLICIES)}")
    return SCRIPTED_POLICIES[name](types.SimpleNamespace(envs=list(eval_envs)), seed=seed)


def load_model(path: str | Path, algo: str) -> Any:
    """Load a checkpoint for evaluation (CPU), through ``sb3_sdqn.load_safe`` when it exists.

    The one place a checkpoint is read; falls back to rl-zoo3's ``ALGOS[algo].load`` (with this project's
    names registered) while the safe loader is not there.
    """
    from sb3_sdqn.zoo import ALGO_CLASSES

    if algo not in ALGO_CLASSES:
        raise ValueError(f"algo={algo!r} is invalid: expected one of {sorted(ALGO_CLASSES)}")
    try:
        from sb3_sdqn.safe_load import load_safe
    except ImportError:  # not there yet: SB3's own loader
        return ALGO_CLASSES[algo].load(str(path), device="cpu")
    return load_safe(str(path), algo_class=ALGO_CLASSES[algo], env=None, device="cpu")
