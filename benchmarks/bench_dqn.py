"""Learner speed benchmark: MaskedSharedDQN vs SB3's DQN vs a raw torch loop, on UAVNoma-v0.

All three run the paper's hyperparameters (MODEL.md §10: 15→70→217 MLP, Adam 1e-3, MSE, batch 128,
one gradient step per env step, target update every 2000 steps) with ``learning_starts`` small, so
the timed steps all train. SB3's DQN ignores the masks but reads ``"obs"`` through the same
``ObsKeysExtractor``, so the networks are identical; the raw loop is what a hand-written masked DQN
costs: masked ε-greedy selection, a numpy ring buffer, the masked Bellman target, one Adam step.
All three use Adam's fused kernel (MaskedDQNPolicy's default), so the ratios measure the libraries'
own overhead. A fourth row, MaskedSharedDQN with PyTorch's default Adam, shows what the fused
kernel saves, and a fifth, MaskedSharedDQN with SB3's ``DictReplayBuffer``, what its default
``LeanDictReplayBuffer`` saves (neither a goal).

Ratios come from ONE run: the learners take turns in rounds (A B C A B C ...) and each one's time is
summed over its rounds, so a change in machine load hits all three alike. The env alone (gym.make's
wrappers, random valid turns) takes its turn in the same rounds; then a pass of MaskedSharedDQN times its
env's ``step`` inside training, where the turn costs about twice as much (the torch step in between evicts
the env's caches). Both shares of a trained step are printed without a goal (README, "Speed": why issue
14's env goal was dropped in the twenty-second stop). The ratios to SB3's DQN and to the raw loop also
print the median and range of their rounds' ratios: how far the machine's noise moves a verdict near its
goal.
Goals: MaskedSharedDQN ÷ SB3 DQN ≥ 0.9, MaskedSharedDQN ÷ raw torch loop ≥ 0.8 (steps/s). The paper run
projected from the steps/s (162 000 steps, every one trained) is printed for MaskedSharedDQN and the raw
loop without a goal: its issue's "≤ 4 min" is a wall time of this machine, and the raw loop's projection
shows that it asks a library to cost at most ~5 % more than a hand-written loop, where the ÷ raw loop goal
allows 25 %. On a miss, a cProfile of MaskedSharedDQN says where its time goes (``--profile`` forces it);
every run splits its trained step (``torch.profiler``) into torch's C++ ops, the matrix products apart,
and the rest.

Then MaskedSharedDQN's throughput on a ``DummyVecEnv`` of n_envs = 1, 4, 8 (one batched forward pass
selects the n envs' actions). SB3 counts ``train_freq = 1`` in vec steps, so with n envs and
``gradient_steps = 1`` it trains once per n env steps (SB3's default): the goal, ≥ 2× env steps/s at
n_envs = 8 vs 1, is judged on that row. A second row keeps the paper's one gradient step per env step
(``gradient_steps = n``); there the n gradient steps of a vec step run one after the other and only the
envs' batched action selection can speed it up, so it is printed without a goal.

Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_dqn.py [--steps N] [--rounds R] [--vec-steps N]``.
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import pstats
import re
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from bench_env import interleaved_rounds, interleaved_seconds, random_turns  # the script's dir: on sys.path
from stable_baselines3 import DQN
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv
from torch import nn

import envs  # noqa: F401  (registers UAVNoma-v0)
from sb3_sdqn.dqn import MaskedSharedDQN
from sb3_sdqn.policies import ObsKeysExtractor

ENV_ID = "UAVNoma-v0"
PAPER_TURNS = 300 * 540  # 300 episodes × 180 s × 3 UAVs
WARMUP = 500  # steps before timing: fills learning_starts and warms torch
PAPER = {  # MODEL.md §10, except learning_starts (small so the timed part trains)
    "learning_rate": 1e-3,
    "buffer_size": 10_000,
    "batch_size": 128,
    "learning_starts": 200,
    "train_freq": 1,
    "gradient_steps": 1,
    "target_update_interval": 2000,
    "exploration_initial_eps": 0.9,
    "exploration_final_eps": 0.0,
    "exploration_fraction": 250 / 300,
    "gamma": 0.99,
}
GOALS = {"SB3 DQN (masks ignored)": 0.9, "raw torch loop": 0.8}
UNFUSED = "MaskedSharedDQN, unfused Adam"  # PyTorch's default Adam: what the fused default saves
SB3_BUFFER = "MaskedSharedDQN, SB3's buffer"  # SB3's DictReplayBuffer: what LeanDictReplayBuffer saves
VEC_ENVS = (1, 4, 8)
VEC_GOAL = 2.0
ENV_ALONE = "env alone, random valid turns"


class RawMaskedDQN:
    """A hand-written masked DQN on one env: the floor any library version is measured against.

    Same work per step as ``MaskedSharedDQN``: ε-greedy among valid actions (ε linear over the
    budget), store the transition with the next state's mask, sample 128, MSE against
    ``r + γ(1 − done)·max_{a' valid} Q_target(s', a')``, clip the gradient norm at 10 (SB3's
    default), one Adam step, and a target copy every ``target_update_interval`` steps.
    """

    def __init__(self, env: gym.Env, total_steps: int, seed: int = 0) -> None:
        th.manual_seed(seed)
        self.env, self.rng = env, np.random.default_rng(seed)
        n_obs, self.n_actions = env.observation_space["obs"].shape[0], int(env.action_space.n)
        self.q_net = nn.Sequential(nn.Linear(n_obs, 70), nn.ReLU(), nn.Linear(70, self.n_actions))
        self.target = nn.Sequential(nn.Linear(n_obs, 70), nn.ReLU(), nn.Linear(70, self.n_actions))
        self.target.load_state_dict(self.q_net.state_dict())
        self.optimizer = th.optim.Adam(self.q_net.parameters(), lr=PAPER["learning_rate"], fused=True)
        size = PAPER["buffer_size"]
        self.obs_buf = np.zeros((size, n_obs), np.float32)
        self.next_obs_buf = np.zeros((size, n_obs), np.float32)
        self.next_mask_buf = np.zeros((size, self.n_actions), bool)
        self.action_buf = np.zeros(size, np.int64)
        self.reward_buf = np.zeros(size, np.float32)
        self.done_buf = np.zeros(size, np.float32)
        self.pos, self.full, self.steps, self.total = 0, False, 0, total_steps
        self.obs, _ = env.reset(seed=seed)

    def epsilon(self) -> float:
        progress = min(self.steps / (PAPER["exploration_fraction"] * self.total), 1.0)
        start, end = PAPER["exploration_initial_eps"], PAPER["exploration_final_eps"]
        return start + progress * (end - start)

    def act(self, obs: dict[str, np.ndarray]) -> int:
        mask = obs["action_mask"].astype(bool)
        if self.rng.random() < self.epsilon():
            return int(self.rng.choice(np.flatnonzero(mask)))
        with th.no_grad():
            q = self.q_net(th.as_tensor(obs["obs"]).unsqueeze(0))[0]  # [n_actions]
        return int(th.where(th.as_tensor(mask), q, th.finfo(q.dtype).min).argmax())

    def train_step(self) -> None:
        size = PAPER["buffer_size"] if self.full else self.pos
        idx = self.rng.integers(0, size, PAPER["batch_size"])
        obs, next_obs = th.from_numpy(self.obs_buf[idx]), th.from_numpy(self.next_obs_buf[idx])
        next_mask = th.from_numpy(self.next_mask_buf[idx])  # [batch, n_actions]
        with th.no_grad():
            next_q = th.where(next_mask, self.target(next_obs), th.finfo(th.float32).min).max(dim=1).values
            next_q = th.where(next_mask.any(dim=1), next_q, 0.0)  # no valid action: 0, never NaN
            reward, done = th.from_numpy(self.reward_buf[idx]), th.from_numpy(self.done_buf[idx])
            y = reward + PAPER["gamma"] * (1 - done) * next_q
        q = self.q_net(obs).gather(1, th.from_numpy(self.action_buf[idx]).unsqueeze(1)).squeeze(1)
        loss = nn.functional.mse_loss(q, y)
        self.optimizer.zero_grad()
        loss.backward()
        th.nn.utils.clip_grad_norm_(self.q_net.parameters(), 10.0)
        self.optimizer.step()

    def learn(self, n_steps: int) -> None:
        for _ in range(n_steps):
            action = self.act(self.obs)
            next_obs, reward, terminated, truncated, _ = self.env.step(action)
            i = self.pos
            self.obs_buf[i], self.next_obs_buf[i] = self.obs["obs"], next_obs["obs"]
            self.next_mask_buf[i] = next_obs["action_mask"]
            self.action_buf[i], self.reward_buf[i], self.done_buf[i] = action, reward, terminated
            self.pos = (i + 1) % PAPER["buffer_size"]
            self.full = self.full or self.pos == 0
            self.obs = self.env.reset()[0] if terminated or truncated else next_obs
            self.steps += 1
            if self.steps > PAPER["learning_starts"]:
                self.train_step()
            if self.steps % PAPER["target_update_interval"] == 0:
                self.target.load_state_dict(self.q_net.state_dict())


class EnvAlone:
    """The env a learner steps (gym.make's wrappers) with random valid actions: the env's part of a step."""

    def __init__(self) -> None:
        self.env = gym.make(ENV_ID)
        self.run = random_turns(self.env)

    def learn(self, n_steps: int) -> None:
        self.run(n_steps)


def make_learners(total_steps: int) -> dict[str, Any]:
    policy_kwargs = {"net_arch": [70], "features_extractor_class": ObsKeysExtractor}
    common = {**PAPER, "policy_kwargs": policy_kwargs, "seed": 0, "device": "cpu", "verbose": 0}
    unfused = {**common, "policy_kwargs": {**policy_kwargs, "optimizer_kwargs": {"fused": False}}}
    fused = {**common, "policy_kwargs": {**policy_kwargs, "optimizer_kwargs": {"fused": True}}}
    return {
        "MaskedSharedDQN": MaskedSharedDQN("MaskedDQNPolicy", gym.make(ENV_ID), loss="mse", **common),
        "SB3 DQN (masks ignored)": DQN("MultiInputPolicy", gym.make(ENV_ID), **fused),
        "raw torch loop": RawMaskedDQN(gym.make(ENV_ID), total_steps),
        UNFUSED: MaskedSharedDQN("MaskedDQNPolicy", gym.make(ENV_ID), loss="mse", **unfused),
        SB3_BUFFER: MaskedSharedDQN(
            "MaskedDQNPolicy", gym.make(ENV_ID), loss="mse", replay_buffer_class=DictReplayBuffer, **common
        ),
        ENV_ALONE: EnvAlone(),
    }


def learn(learner: Any, n_steps: int) -> None:
    if isinstance(learner, RawMaskedDQN | EnvAlone):
        learner.learn(n_steps)
    else:
        learner.learn(n_steps, reset_num_timesteps=False)


def profile(learner: Any, n_steps: int, top: int = 24) -> str:
    """cProfile of ``n_steps`` of ``learn``: cumulative ms per env step of the library's functions."""
    profiler = cProfile.Profile()
    profiler.enable()
    learn(learner, n_steps)
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # {(file, line, name): (cc, ncalls, tottime, cumtime, callers)}
    rows = []
    for (path, line, name), (_, ncalls, _, cumtime, _) in stats.items():
        where = re.search(
            r"(stable_baselines3|sb3_contrib|sb3_sdqn|envs/uav_noma|torch/optim|torch/nn/utils)/.*", path
        )
        if where or name in ("deepcopy", "run_backward"):
            rows.append((cumtime, ncalls, f"{where[0] if where else path.rsplit('/', 1)[-1]}:{line}({name})"))
    lines = [f"{'ms/step':>8} {'calls/step':>10}  function (cumulative, profiler overhead included)"]
    for cumtime, ncalls, where in sorted(rows, reverse=True)[:top]:
        lines.append(f"{cumtime / n_steps * 1e3:8.3f} {ncalls / n_steps:10.2f}  {where}")
    return "\n".join(lines)


def op_split(learner: Any, n_steps: int, seconds_per_step: float) -> str:
    """Where a trained step's time goes: torch's C++ ops (matrix products apart) vs the rest, µs per step.

    The ops' self time comes from ``torch.profiler`` over ``n_steps`` of ``learn``; the step's time is the
    learner's row of the table (``seconds_per_step``, all rounds). The rest is Python (SB3, torch's Python
    layers, the autograd engine's bookkeeping), the env and its wrappers.
    """
    with th.profiler.profile(activities=[th.profiler.ProfilerActivity.CPU]) as prof:
        learn(learner, n_steps)
    ops = [e for e in prof.key_averages() if e.key.startswith("aten::")]
    total = sum(e.self_cpu_time_total for e in ops) / n_steps  # µs
    gemm = sum(e.self_cpu_time_total for e in ops if e.key in ("aten::mm", "aten::addmm")) / n_steps
    step = seconds_per_step * 1e6
    return (
        f"{step:.0f} µs per trained step: torch C++ ops {total:.0f} µs (matrix products {gemm:.0f}, "
        f"the other ops {total - gemm:.0f}; profiled), the rest {step - total:.0f} µs"
    )


def vec_throughput(steps: int, rounds: int) -> None:
    """Env steps/s of MaskedSharedDQN on DummyVecEnv(n), n in VEC_ENVS, two replay ratios; prints a table."""
    policy_kwargs = {"net_arch": [70], "features_extractor_class": ObsKeysExtractor}
    common = {**PAPER, "policy_kwargs": policy_kwargs, "seed": 0, "device": "cpu", "verbose": 0}
    modes = {"1 grad step / env step": lambda n: n, "1 grad step / vec step": lambda n: 1}
    learners = {  # n_envs = 1 is the same run in both modes: built once
        (mode, n): MaskedSharedDQN(
            "MaskedDQNPolicy",
            make_vec_env(ENV_ID, n_envs=n, seed=0, vec_env_cls=DummyVecEnv),
            loss="mse",
            **{**common, "gradient_steps": grad(n)},
        )
        for i, (mode, grad) in enumerate(modes.items())
        for n in VEC_ENVS
        if n > 1 or i == 0
    }
    for model in learners.values():
        model.learn(WARMUP, reset_num_timesteps=False)
    seconds, done = dict.fromkeys(learners, 0.0), dict.fromkeys(learners, 0)
    per_round = max(steps // rounds, max(VEC_ENVS))
    for _ in range(rounds):
        for key, model in learners.items():
            before, start = model.num_timesteps, time.perf_counter()
            model.learn(per_round, reset_num_timesteps=False)  # SB3 adds num_timesteps: per_round more
            seconds[key] += time.perf_counter() - start
            done[key] += model.num_timesteps - before
    print(f"\nMaskedSharedDQN on DummyVecEnv, ~{per_round * rounds} timed env steps each (batch 128):")
    first = next(iter(modes))
    for mode in modes:
        keys = {n: (mode if n > 1 else first, n) for n in VEC_ENVS}
        rate = {n: done[key] / seconds[key] for n, key in keys.items()}
        for n in VEC_ENVS:
            print(
                f"  n_envs={n}  {mode:24s} {rate[n]:7.0f} env steps/s  ({rate[n] / rate[1]:4.2f} × n_envs=1)"
            )
        ratio = rate[VEC_ENVS[-1]] / rate[1]
        if mode == first:  # n gradient steps a vec step, one after the other: no goal (module docstring)
            print(f"ratio n_envs=8 ÷ n_envs=1, {mode:24s} = {ratio:5.2f}   (no goal: n grad steps a step)")
            continue
        verdict = "OK" if ratio >= VEC_GOAL else "MISSED"
        print(f"ratio n_envs=8 ÷ n_envs=1, {mode:24s} = {ratio:5.2f}   (goal ≥ {VEC_GOAL})  {verdict}")


def env_seconds_in_training(learner: MaskedSharedDQN, n_steps: int) -> float:
    """Seconds per env turn spent in the unwrapped env's ``step`` during ``n_steps`` of ``learn``.

    Timed one call at a time (two clock reads, ~0.1 µs); the step's instance attribute is removed after.
    """
    env = learner.get_env().envs[0].unwrapped
    env_step, spent = env.step, 0.0

    def timed(action: int) -> tuple:
        nonlocal spent
        start = time.perf_counter()
        try:
            return env_step(action)
        finally:
            spent += time.perf_counter() - start

    env.step = timed
    try:
        learn(learner, n_steps)
    finally:
        del env.step
    return spent / n_steps


def spread(numerator: list[float], denominator: list[float]) -> str:
    """The ratio ``numerator[i] / denominator[i]`` of each round (times of the same rounds), as text:
    its median and range, which say how far the machine's noise moves a verdict near its goal."""
    ratios = np.divide(numerator, denominator)
    return f"rounds: median {np.median(ratios):.2f}, {ratios.min():.2f}–{ratios.max():.2f}"


def sample_seconds(buffers: dict[str, Any], samples: int = 2000, rounds: int = 5) -> dict[str, float]:
    """Mean wall time of one ``sample(128)`` per replay buffer (s), the buffers taking turns in rounds."""

    def sampler(buffer: Any) -> Callable[[int], None]:
        return lambda n: [buffer.sample(PAPER["batch_size"]) for _ in range(n)]

    return interleaved_seconds({name: (sampler(b), samples) for name, b in buffers.items()}, rounds)


def main() -> None:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=raw)
    parser.add_argument("--steps", type=int, default=4500, help="timed env steps per learner (all rounds)")
    parser.add_argument("--rounds", type=int, default=9, help="rounds the timed steps are split into")
    parser.add_argument("--profile", action="store_true", help="profile even if goals are met")
    parser.add_argument(
        "--vec-steps", type=int, default=1600, help="timed env steps per n_envs row (0: skip)"
    )
    args = parser.parse_args()
    th.set_num_threads(1)  # the paper's network is tiny: one thread is fastest, and all learners get the same

    total = WARMUP + args.steps
    learners = make_learners(total)
    for learner in learners.values():
        learn(learner, WARMUP)
    jobs = {name: (functools.partial(learn, learner), args.steps) for name, learner in learners.items()}
    rounds = interleaved_rounds(jobs, args.rounds)  # seconds per step of each round
    per_round = max(args.steps // args.rounds, 1)

    timed = per_round * args.rounds
    print(f"UAVNoma-v0, batch 128, one gradient step per env step, {timed} timed steps per learner")
    rate = {name: len(times) / sum(times) for name, times in rounds.items()}
    for name, steps_per_s in rate.items():
        print(f"  {name:30s} {steps_per_s:7.0f} steps/s  ({1e3 / steps_per_s:5.2f} ms/step)")
    minutes = {name: PAPER_TURNS / rate[name] / 60 for name in ("MaskedSharedDQN", "raw torch loop")}
    print(f"projected paper run (300 episodes × 540 turns = {PAPER_TURNS} steps, no eval): "
          f"{minutes['MaskedSharedDQN']:.1f} min with MaskedSharedDQN, {minutes['raw torch loop']:.1f} min "
          "with the raw torch loop (no goal: see ÷ raw torch loop)")  # fmt: skip
    split = op_split(learners["MaskedSharedDQN"], per_round, 1 / rate["MaskedSharedDQN"])
    print(f"  MaskedSharedDQN ({per_round} steps profiled): {split}")
    missed = False
    for name, goal in GOALS.items():
        ratio = rate["MaskedSharedDQN"] / rate[name]
        verdict = "OK" if ratio >= goal else "MISSED"
        missed |= verdict == "MISSED"
        print(f"ratio MaskedSharedDQN ÷ {name:24s} = {ratio:5.2f}   (goal ≥ {goal})  {verdict}  "
              f"{spread(rounds[name], rounds['MaskedSharedDQN'])}")  # fmt: skip
    in_training = env_seconds_in_training(learners["MaskedSharedDQN"], per_round)
    step, alone = 1 / rate["MaskedSharedDQN"], 1 / rate[ENV_ALONE]
    print(f"the env: {alone * 1e6:.0f} µs a turn alone ({alone / step:.2f} of a trained step), "
          f"{in_training * 1e6:.0f} µs inside MaskedSharedDQN's training ({in_training / step:.2f}; "
          f"{per_round} steps, its step() timed)   (no goal)")  # fmt: skip
    print(f"fused Adam (the policy's default): {rate['MaskedSharedDQN'] / rate[UNFUSED]:.2f} × the steps/s "
          "of PyTorch's default Adam")  # fmt: skip
    print(f"LeanDictReplayBuffer (the default): {rate['MaskedSharedDQN'] / rate[SB3_BUFFER]:.2f} × the "
          "steps/s with SB3's DictReplayBuffer")  # fmt: skip
    sample = sample_seconds({
        "lean": learners["MaskedSharedDQN"].replay_buffer, "sb3": learners[SB3_BUFFER].replay_buffer
    })  # fmt: skip
    lean_us, sb3_us = sample["lean"] * 1e6, sample["sb3"] * 1e6
    print(f"  one sample(128): {lean_us:.0f} µs (LeanDictReplayBuffer) vs {sb3_us:.0f} µs "
          f"(DictReplayBuffer), {sb3_us / lean_us:.2f} × faster")  # fmt: skip
    if args.vec_steps:
        vec_throughput(args.vec_steps, args.rounds)
    if missed or args.profile:
        for name in ("MaskedSharedDQN", "SB3 DQN (masks ignored)"):
            print(f"\ncProfile of {name}, {per_round} steps:")
            print(profile(learners[name], per_round))


if __name__ == "__main__":
    main()
