"""Env speed and memory benchmark (UAV-NOMA simulator). Ratios come from ONE run (machine noise cancels).

Prints, for each scenario preset (MODEL.md §2.5), the env's cost per turn (one UAV's decision) with
random valid actions, its ratio to the default (paper) config and that ratio per unit of K/K_paper, and the
memory one env holds once built and reset (tracemalloc: Python and numpy allocations). Then the time of
one reference torch training step (MLP (3U+K)→70→A, batch 128, Adam, plus one action selection) and its
CPU vs GPU ratio at batch 128 and at a large batch (rows say "no GPU: skipped" without CUDA).
Goals: cost per turn grows at most linearly in K, ≤ 3 × the default at (10, 50). The env turn ÷ torch
step (default) is printed without a goal: its issue's ≤ 0.10 asks vectorized numpy for ~60 calls a turn,
where the physics takes ~100 at ~1 µs each whatever the array size (README, "Speed": why it was dropped).
bench_dqn.py prints the env's share of a trained step, alone and inside training.

All of it is timed in rounds (every preset, then the torch step, then again; ``--rounds``), each job's
time summed over its rounds, so a change of machine load during the run hits every row alike. Timed one
after the other (before 2026-12-24's twenty-first stop), one run gave 140 µs per turn for the bare paper
env and 99 µs for the same env through its wrappers, which add work: the VM's load had changed between.

The random policy draws ``valid[rng.integers(n)]`` (one small call): picking an action is the policy's
cost, not the env's (``rng.choice`` alone costs ~5 µs, ~5 % of a turn).

Then a paper turn is split into its parts: the env's own methods timed one call at a time, a clock read
each (``--no-split`` skips it).

Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_env.py [--turns N] [--rounds R] [--no-split]``.
"""

from __future__ import annotations

import argparse
import gc
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.config import SCENARIO_PRESETS

DEFAULT = "paper"
WRAPPED = "paper via gym.make"
TORCH = "reference torch step"
LARGE_BATCH = 4096


def random_turns(stepper: gym.Env) -> Callable[[int], None]:
    """``run(n)``: n steps (UAV turns) of ``stepper`` with uniformly random valid actions, resets included."""
    rng = np.random.default_rng(0)
    obs, _ = stepper.reset(seed=0)

    def run(n: int) -> None:
        nonlocal obs
        for _ in range(n):
            valid = np.flatnonzero(obs["action_mask"])
            obs, _, done, _, _ = stepper.step(int(valid[rng.integers(valid.size)]))
            if done:  # resets are part of the cost: they happen once per episode in training too
                obs, _ = stepper.reset()

    return run


def turn_runner(kwargs: dict, wrapped: bool) -> Callable[[int], None]:
    """:func:`random_turns` of a new env (with gym.make's wrappers or bare), warmed up once."""
    env = gym.make("UAVNoma-v0", **kwargs)
    run = random_turns(env if wrapped else env.unwrapped)
    run(200)  # warm-up
    return run


def interleaved_rounds(
    jobs: dict[str, tuple[Callable[[int], None], int]], rounds: int
) -> dict[str, list[float]]:
    """Seconds per unit of each job ``{name: (run, units)}`` in each round, in turns (A B C A B C ...).

    Every job does ``units / rounds`` units per round (at least one), so a change of machine load during
    the run hits every job alike and the ratios of one run hold.
    """
    times: dict[str, list[float]] = {name: [] for name in jobs}
    for _ in range(rounds):
        for name, (run, units) in jobs.items():
            n = max(units // rounds, 1)
            start = time.perf_counter()
            run(n)
            times[name].append((time.perf_counter() - start) / n)
    return times


def interleaved_seconds(jobs: dict[str, tuple[Callable[[int], None], int]], rounds: int) -> dict[str, float]:
    """Mean seconds per unit of each job over the rounds of :func:`interleaved_rounds`."""
    return {name: sum(times) / len(times) for name, times in interleaved_rounds(jobs, rounds).items()}


PROFILED_PARTS = {  # UAVNomaEnv method: what it is (MODEL.md §2, the order of a turn)
    "_candidate_rates": "scoring the acting UAV's valid actions (rates of every move × gear)",
    "_move_uav": "executing the move and the gear",
    "_observation": "the next observation",
    "_new_time_step_channel": "the new time step's channel (once per U turns)",
    "_recluster": "K-means re-clustering (t = 0, T_r, 2·T_r)",
}


def turn_parts(kwargs: dict, turns: int) -> tuple[float, dict[str, float]]:
    """Seconds per turn of the env's step and of each of its parts (:data:`PROFILED_PARTS`), timed by
    wrapping the parts of one env (a clock read per call, ~0.1 µs: far less than cProfile's inflation).
    """
    env = gym.make("UAVNoma-v0", **kwargs).unwrapped
    spent = dict.fromkeys(PROFILED_PARTS, 0.0)

    def timed(name: str, method: Callable) -> Callable:
        def wrapper(*args: Any, **kw: Any) -> Any:
            start = time.perf_counter()
            try:
                return method(*args, **kw)
            finally:
                spent[name] += time.perf_counter() - start

        return wrapper

    for name in PROFILED_PARTS:
        setattr(env, name, timed(name, getattr(env, name)))
    run = random_turns(env)
    run(200)  # warm-up
    spent.update(dict.fromkeys(spent, 0.0))
    start = time.perf_counter()
    run(turns)
    total = (time.perf_counter() - start) / turns
    return total, {name: seconds / turns for name, seconds in spent.items()}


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


def torch_step_runner(
    n_obs: int, n_actions: int, batch: int = 128, device: str = "cpu"
) -> Callable[[int], None]:
    """``run(n)``: n DQN-style gradient steps (MSE, Adam), each with one greedy action selection."""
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

    def run(n: int) -> None:
        for _ in range(n):
            step()
        if device != "cpu":
            th.cuda.synchronize()

    run(30)  # warm-up
    return run


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--turns", type=int, default=5000, help="timed env steps of the default config")
    parser.add_argument("--rounds", type=int, default=5, help="rounds the timed work is split into")
    parser.add_argument("--no-split", action="store_true", help="skip the split of a paper turn into parts")
    args = parser.parse_args()
    th.set_num_threads(1)
    verdict = {True: "OK", False: "MISSED"}

    cfgs = {name: gym.make("UAVNoma-v0", preset=name).unwrapped.cfg for name in SCENARIO_PRESETS}
    default_env = gym.make("UAVNoma-v0").unwrapped
    n_obs, n_actions = default_env.observation_space["obs"].shape[0], int(default_env.action_space.n)
    jobs: dict[str, tuple[Callable[[int], None], int]] = {}
    for name, cfg in cfgs.items():
        # fewer turns for the big fleets (a turn costs more), at least two time steps of every UAV
        turns = max(args.turns * 6 // cfg.n_users, 2 * cfg.n_uavs, 200)
        jobs[name] = (turn_runner({"preset": name}, wrapped=False), turns)
    jobs[WRAPPED] = (turn_runner({}, wrapped=True), args.turns)
    jobs[TORCH] = (torch_step_runner(n_obs, n_actions), 300)
    seconds = interleaved_seconds(jobs, args.rounds)
    per_turn = {name: seconds[name] for name in cfgs}

    print(f"{'preset':14s} {'U':>3s} {'K':>4s} {'υ':>3s} {'area':>6s} {'µs/turn':>8s} {'turns/s':>8s} "
          f"{'÷ paper':>8s} {'÷ (K/6)':>8s} {'MB/env':>7s}")  # fmt: skip
    for name, cfg in cfgs.items():
        scale = per_turn[name] / per_turn[DEFAULT]
        per_k = scale / (cfg.n_users / cfgs[DEFAULT].n_users)
        mb = bytes_per_env({"preset": name}) / 2**20
        print(f"{name:14s} {cfg.n_uavs:3d} {cfg.n_users:4d} {cfg.capacity:3d} {cfg.area_size_m:6.0f} "
              f"{per_turn[name] * 1e6:8.1f} {1 / per_turn[name]:8.0f} {scale:8.2f} "
              f"{per_k:8.2f} {mb:7.2f}")  # fmt: skip
    print(f"paper via gym.make wrappers: {seconds[WRAPPED] * 1e6:.1f} µs/turn")
    torch_step = seconds[TORCH]
    what = f"({n_obs}→70→{n_actions}, batch 128, Adam + 1 selection)"
    print(f"reference torch step {what}: {torch_step * 1e6:.1f} µs")
    for batch in (128, LARGE_BATCH):
        if not th.cuda.is_available():
            print(f"CPU ÷ GPU torch step, batch {batch:4d}: no GPU: skipped")
            continue
        runners = {
            "cpu": (torch_step_runner(n_obs, n_actions, batch), 100),
            "cuda": (torch_step_runner(n_obs, n_actions, batch, "cuda"), 100),
        }
        cpu, gpu = interleaved_seconds(runners, args.rounds).values()
        print(f"CPU ÷ GPU torch step, batch {batch:4d}: {cpu / gpu:5.2f}  (CPU {cpu * 1e6:.0f} µs, "
              f"GPU {gpu * 1e6:.0f} µs, {th.cuda.get_device_name()})")  # fmt: skip
    fleet = per_turn["fleet_10_50"] / per_turn[DEFAULT]
    linear = all(per_turn[n] / per_turn[DEFAULT] <= cfgs[n].n_users / cfgs[DEFAULT].n_users for n in per_turn)
    share = per_turn[DEFAULT] / torch_step
    print(f"ratio cost/turn fleet_10_50 ÷ paper  = {fleet:5.2f}   (goal ≤ 3)    {verdict[fleet <= 3]}")
    print(f"cost/turn ÷ paper ≤ K/6 at every preset (at most linear in K): {verdict[linear]}")
    print(f"ratio env turn ÷ torch step (paper)  = {share:5.2f}   (no goal: README, Speed)")
    if not args.no_split:
        total, parts = turn_parts({}, args.turns)
        print(f"\nwhere a paper turn goes ({args.turns} turns, random valid actions): {total * 1e6:.1f} µs")
        for name, seconds in parts.items():
            print(f"  {seconds * 1e6:6.1f} µs  {seconds / total:4.0%}  {PROFILED_PARTS[name]} ({name})")
        rest = total - sum(parts.values())
        what = "the rest: step()'s own code (reward, QoS rule, info) and the random policy"
        print(f"  {rest * 1e6:6.1f} µs  {rest / total:4.0%}  {what}")


if __name__ == "__main__":
    main()
