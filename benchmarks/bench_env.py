"""Env speed benchmark (issue: UAV-NOMA simulator). Ratios come from ONE run, so machine noise cancels.

Prints env turns/s with random valid actions at the default config and at (U, K) = (10, 50), and the
time of one reference torch training step (MLP (3U+K)→70→A, batch 128, Adam, plus one action
selection). Goals: cost per turn at (10, 50) ÷ default ≤ 3; env cost per turn ÷ torch step ≤ 0.10.

Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_env.py [--turns N]``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch as th

import envs  # noqa: F401  (registers UAVNoma-v0)

CONFIGS = {
    "default (U=3, K=6)": {},
    "large (U=10, K=50, υ=5)": {"n_uavs": 10, "n_users": 50, "max_users_per_uav": 5},
}


def seconds_per_turn(kwargs: dict, turns: int, wrapped: bool) -> float:
    """Mean wall time of one env step (one UAV's turn) with uniformly random valid actions, s."""
    env = gym.make("UAVNoma-v0", **kwargs)
    core = env.unwrapped
    stepper = env if wrapped else core
    rng = np.random.default_rng(0)
    stepper.reset(seed=0)
    for _ in range(200):  # warm-up
        _, _, done, _, _ = stepper.step(int(rng.choice(np.flatnonzero(core.action_masks()))))
        if done:
            stepper.reset()
    start = time.perf_counter()
    for _ in range(turns):
        _, _, done, _, _ = stepper.step(int(rng.choice(np.flatnonzero(core.action_masks()))))
        if done:  # resets are part of the cost: they happen once per episode in training too
            stepper.reset()
    return (time.perf_counter() - start) / turns


def seconds_per_torch_step(n_obs: int, n_actions: int, repeats: int = 300) -> float:
    """One DQN-style gradient step (batch 128, MSE, Adam) plus one greedy action selection, s."""
    th.manual_seed(0)
    q_net = th.nn.Sequential(th.nn.Linear(n_obs, 70), th.nn.ReLU(), th.nn.Linear(70, n_actions))
    target = th.nn.Sequential(th.nn.Linear(n_obs, 70), th.nn.ReLU(), th.nn.Linear(70, n_actions))
    opt = th.optim.Adam(q_net.parameters(), lr=1e-3)
    obs, next_obs = th.rand(128, n_obs), th.rand(128, n_obs)
    actions, rewards = th.randint(0, n_actions, (128, 1)), th.rand(128)
    single = th.rand(1, n_obs)

    def step() -> None:
        with th.no_grad():
            q_net(single).argmax(dim=1)
            y = rewards + 0.99 * target(next_obs).max(dim=1).values
        q = q_net(obs).gather(1, actions).squeeze(1)
        loss = th.nn.functional.mse_loss(q, y)
        opt.zero_grad()
        loss.backward()
        opt.step()

    for _ in range(30):
        step()
    start = time.perf_counter()
    for _ in range(repeats):
        step()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--turns", type=int, default=5000, help="timed env steps per config")
    args = parser.parse_args()
    th.set_num_threads(1)

    per_turn = {}
    for name, kwargs in CONFIGS.items():
        raw = seconds_per_turn(kwargs, args.turns, wrapped=False)
        made = seconds_per_turn(kwargs, args.turns, wrapped=True)
        per_turn[name] = raw
        print(f"{name:26s} {1 / raw:9.0f} turns/s  ({raw * 1e6:7.1f} µs/turn; via gym.make wrappers "
              f"{made * 1e6:7.1f} µs/turn)")  # fmt: skip
    default_env = gym.make("UAVNoma-v0").unwrapped
    torch_step = seconds_per_torch_step(
        default_env.observation_space["obs"].shape[0], default_env.action_space.n
    )
    print(f"reference torch step (15→70→217, batch 128, Adam + 1 selection): {torch_step * 1e6:.1f} µs")
    names = list(CONFIGS)
    scale = per_turn[names[1]] / per_turn[names[0]]
    share = per_turn[names[0]] / torch_step
    verdict = {True: "OK", False: "MISSED"}
    print(f"ratio cost/turn large ÷ default       = {scale:5.2f}   (goal ≤ 3)    {verdict[scale <= 3]}")
    print(f"ratio env turn ÷ torch step (default) = {share:5.2f}   (goal ≤ 0.10) {verdict[share <= 0.10]}")


if __name__ == "__main__":
    main()
