"""Env speed and memory benchmark (UAV-NOMA simulator). Ratios come from ONE run (machine noise cancels).

Prints, for each scenario preset (MODEL.md §2.5), the env's cost per turn (one UAV's decision) with
random valid actions, its ratio to the default (paper) config and that ratio per unit of K/K_paper, and the
memory one env holds once built and reset (tracemalloc: Python and numpy allocations). Then the time of
one reference torch training step (MLP (3U+K)→70→A, batch 128, Adam, plus one action selection) and its
CPU vs GPU ratio at batch 128 and at a large batch (rows say "no GPU: skipped" without CUDA).
Goals: cost per turn grows at most linearly in K, ≤ 3 × the default at (10, 50); env turn ÷ torch step
(default) ≤ 0.10.

The random policy draws ``valid[rng.integers(n)]`` (one small call): picking an action is the policy's
cost, not the env's (``rng.choice`` alone costs ~5 µs, ~5 % of a turn).

Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_env.py [--turns N]``.
"""

from __future__ import annotations

import argparse
import gc
import time
import tracemalloc

import gymnasium as gym
import numpy as np
import torch as th

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.config import SCENARIO_PRESETS

DEFAULT = "paper"
LARGE_BATCH = 4096


def seconds_per_turn(kwargs: dict, turns: int, wrapped: bool) -> float:
    """Mean wall time of one env step (one UAV's turn) with uniformly random valid actions, s."""
    env = gym.make("UAVNoma-v0", **kwargs)
    stepper = env if wrapped else env.unwrapped
    rng = np.random.default_rng(0)
    obs, _ = stepper.reset(seed=0)

    def run(n: int) -> None:
        nonlocal obs
        for _ in range(n):
            valid = np.flatnonzero(obs["action_mask"])
            obs, _, done, _, _ = stepper.step(int(valid[rng.integers(valid.size)]))
            if done:  # resets are part of the cost: they happen once per episode in training too
                obs, _ = stepper.reset()

    run(200)  # warm-up
    start = time.perf_counter()
    run(turns)
    return (time.perf_counter() - start) / turns


def bytes_per_env(kwargs: dict) -> int:
    """Bytes allocated (Python objects and numpy arrays) and still held by one env built and reset."""
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        env = gym.make("UAVNoma-v0", **kwargs)
        env.reset(seed=0)
        gc.collect()
        held = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    del env
    return held


def seconds_per_torch_step(
    n_obs: int, n_actions: int, repeats: int = 300, batch: int = 128, device: str = "cpu"
) -> float:
    """One DQN-style gradient step (MSE, Adam) plus one greedy action selection, s."""
    th.manual_seed(0)
    q_net = th.nn.Sequential(th.nn.Linear(n_obs, 70), th.nn.ReLU(), th.nn.Linear(70, n_actions)).to(device)
    target = th.nn.Sequential(th.nn.Linear(n_obs, 70), th.nn.ReLU(), th.nn.Linear(70, n_actions)).to(device)
    opt = th.optim.Adam(q_net.parameters(), lr=1e-3)
    obs, next_obs = th.rand(batch, n_obs, device=device), th.rand(batch, n_obs, device=device)
    actions, rewards = th.randint(0, n_actions, (batch, 1), device=device), th.rand(batch, device=device)
    single = th.rand(1, n_obs, device=device)

    def step() -> None:
        with th.no_grad():
            int(q_net(single).argmax(dim=1))  # the action goes back to the env: a sync on a GPU
            y = rewards + 0.99 * target(next_obs).max(dim=1).values
        q = q_net(obs).gather(1, actions).squeeze(1)
        loss = th.nn.functional.mse_loss(q, y)
        opt.zero_grad()
        loss.backward()
        opt.step()

    for _ in range(30):
        step()
    if device != "cpu":
        th.cuda.synchronize()
    start = time.perf_counter()
    for _ in range(repeats):
        step()
    if device != "cpu":
        th.cuda.synchronize()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--turns", type=int, default=5000, help="timed env steps of the default config")
    args = parser.parse_args()
    th.set_num_threads(1)
    verdict = {True: "OK", False: "MISSED"}

    per_turn, n_users = {}, {}
    print(f"{'preset':14s} {'U':>3s} {'K':>4s} {'υ':>3s} {'area':>6s} {'µs/turn':>8s} {'turns/s':>8s} "
          f"{'÷ paper':>8s} {'÷ (K/6)':>8s} {'MB/env':>7s}")  # fmt: skip
    for name in SCENARIO_PRESETS:
        kwargs = {"preset": name}
        cfg = gym.make("UAVNoma-v0", **kwargs).unwrapped.cfg
        n_users[name] = cfg.n_users
        # fewer turns for the big fleets (a turn costs more), at least two time steps of every UAV
        turns = max(args.turns * 6 // cfg.n_users, 2 * cfg.n_uavs, 200)
        per_turn[name] = seconds_per_turn(kwargs, turns, wrapped=False)
        scale = per_turn[name] / per_turn[DEFAULT]
        per_k = scale / (cfg.n_users / n_users[DEFAULT])
        mb = bytes_per_env(kwargs) / 2**20
        print(f"{name:14s} {cfg.n_uavs:3d} {cfg.n_users:4d} {cfg.capacity:3d} {cfg.area_size_m:6.0f} "
              f"{per_turn[name] * 1e6:8.1f} {1 / per_turn[name]:8.0f} {scale:8.2f} "
              f"{per_k:8.2f} {mb:7.2f}")  # fmt: skip
    made = seconds_per_turn({}, args.turns, wrapped=True)
    print(f"paper via gym.make wrappers: {made * 1e6:.1f} µs/turn")
    default_env = gym.make("UAVNoma-v0").unwrapped
    n_obs, n_actions = default_env.observation_space["obs"].shape[0], int(default_env.action_space.n)
    torch_step = seconds_per_torch_step(n_obs, n_actions)
    what = f"({n_obs}→70→{n_actions}, batch 128, Adam + 1 selection)"
    print(f"reference torch step {what}: {torch_step * 1e6:.1f} µs")
    for batch in (128, LARGE_BATCH):
        if not th.cuda.is_available():
            print(f"CPU ÷ GPU torch step, batch {batch:4d}: no GPU: skipped")
            continue
        cpu = torch_step if batch == 128 else seconds_per_torch_step(n_obs, n_actions, 100, batch)
        gpu = seconds_per_torch_step(n_obs, n_actions, 100, batch, "cuda")
        print(f"CPU ÷ GPU torch step, batch {batch:4d}: {cpu / gpu:5.2f}  (CPU {cpu * 1e6:.0f} µs, "
              f"GPU {gpu * 1e6:.0f} µs, {th.cuda.get_device_name()})")  # fmt: skip
    fleet = per_turn["fleet_10_50"] / per_turn[DEFAULT]
    linear = all(per_turn[n] / per_turn[DEFAULT] <= n_users[n] / n_users[DEFAULT] for n in per_turn)
    share = per_turn[DEFAULT] / torch_step
    print(f"ratio cost/turn fleet_10_50 ÷ paper  = {fleet:5.2f}   (goal ≤ 3)    {verdict[fleet <= 3]}")
    print(f"cost/turn ÷ paper ≤ K/6 at every preset (at most linear in K): {verdict[linear]}")
    print(f"ratio env turn ÷ torch step (paper)  = {share:5.2f}   (goal ≤ 0.10) {verdict[share <= 0.10]}")


if __name__ == "__main__":
    main()
