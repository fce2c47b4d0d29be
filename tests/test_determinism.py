"""Reproducibility: the same seed and config give the same env episode and the same training losses.

On the CPU with one torch thread, ``MaskedSharedDQN`` on UAVNoma-v0 must produce bit-identical TD
losses for its first ``N_UPDATES`` gradient steps, in two runs of one process and in two fresh
processes (with different ``PYTHONHASHSEED``, so nothing may depend on set or dict-of-str order).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.utils import set_random_seed

import envs  # noqa: F401  (registers UAVNoma-v0)
from sb3_sdqn import MaskedSharedDQN

ROOT = Path(__file__).resolve().parents[1]
N_UPDATES = 50
LEARNING_STARTS = 64
# 60 turns an episode, 4 re-clusterings; users on the CCC (test_env_digest's losses were recorded so)
CONFIG = {"duration_s": 20.0, "recluster_interval_s": 5.0, "user_start_radius_m": 0.0}


def episode(seed: int, config: dict | None = None) -> dict[str, list]:
    """One episode of UAVNoma-v0 under random valid actions drawn from ``seed``: every output, as lists."""
    env = gym.make("UAVNoma-v0", **(config or CONFIG))
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    record: dict[str, list] = {"obs": [obs["obs"].tolist()], "mask": [obs["action_mask"].tolist()]}
    record.update(reward=[], sum_rate=[], serving=[], uav_xyz=[], user_xy=[], actions=[])
    sim = env.unwrapped.sim
    terminated = False
    while not terminated:
        action = int(rng.choice(np.flatnonzero(obs["action_mask"])))
        obs, reward, terminated, truncated, info = env.step(action)
        assert not truncated
        record["actions"].append(action)
        record["obs"].append(obs["obs"].tolist())
        record["mask"].append(obs["action_mask"].tolist())
        record["reward"].append(float(reward))
        record["sum_rate"].append(float(info["sum_rate_kbps"]))
        record["serving"].append(sim.serving.tolist())
        record["uav_xyz"].append(sim.uav_xyz_m.tolist())
        record["user_xy"].append(sim.user_xy_m.tolist())
    return record


def training_losses(seed: int, n_updates: int = N_UPDATES) -> list[float]:
    """TD losses of the first ``n_updates`` gradient steps of a seeded MaskedSharedDQN (CPU, 1 thread)."""
    threads = th.get_num_threads()
    th.set_num_threads(1)
    try:
        set_random_seed(seed)
        model = MaskedSharedDQN(
            "MaskedDQNPolicy",
            gym.make("UAVNoma-v0", **CONFIG),
            learning_starts=LEARNING_STARTS,
            buffer_size=1_000,
            batch_size=32,
            train_freq=1,
            gradient_steps=1,
            target_update_interval=20,
            exploration_fraction=0.5,
            policy_kwargs={"net_arch": [70]},
            loss="mse",
            seed=seed,
            device="cpu",
        )
        losses: list[float] = []
        td_loss = model._td_loss

        def recording(replay_data):
            loss = td_loss(replay_data)
            losses.append(loss.item())
            return loss

        model._td_loss = recording  # type: ignore[method-assign]
        # SB3 trains once num_timesteps > learning_starts: steps 65 … 64 + n_updates
        model.learn(LEARNING_STARTS + n_updates)
        return losses
    finally:
        th.set_num_threads(threads)


SCRIPT = """
import json, sys
sys.path.insert(0, {tests!r})
from test_determinism import episode, training_losses
seed = int(sys.argv[1])
print(json.dumps({{"losses": training_losses(seed), "episode": episode(seed)}}))
"""


def test_same_seed_and_config_give_the_identical_episode():
    first, second = episode(3), episode(3)
    assert len(first["reward"]) == 60  # 20 s × 3 UAVs
    assert first == second  # every observation, mask, reward, rate, association and position
    other = episode(4)
    assert other["user_xy"] != first["user_xy"] and other["reward"] != first["reward"]


def test_same_seed_gives_identical_losses_in_process():
    first, second = training_losses(0), training_losses(0)
    assert len(first) == N_UPDATES
    assert all(np.isfinite(first)) and min(first) > 0 and len(set(first)) > 1
    assert first == second  # bit-identical floats
    assert training_losses(1) != first  # the seed matters: the test is not vacuous


def test_same_seed_gives_identical_losses_and_episode_in_fresh_processes():
    script = SCRIPT.format(tests=str(ROOT / "tests"))
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", script, "0"],
            cwd=ROOT,
            env={**os.environ, "PYTHONHASHSEED": hash_seed},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for hash_seed in ("1", "2")
    ]
    results = []
    for proc in procs:
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err[-2000:]
        results.append(json.loads(out.strip().splitlines()[-1]))
    assert len(results[0]["losses"]) == N_UPDATES
    assert results[0] == results[1]
    assert results[0]["losses"] == training_losses(0)  # and equal to this process's run
    assert results[0]["episode"] == episode(0)
