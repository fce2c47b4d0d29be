"""Pieces of the speed benchmarks: bench_env's timing in rounds and split of a turn into parts, and
bench_dqn's timing of the env (alone and inside training) and its per-round spread.

No speed is asserted here (benchmarks print ratios; see the module docstrings of benchmarks/).
"""

from __future__ import annotations

import gymnasium as gym
from benchmark_scripts import load_benchmark

bench_env = load_benchmark("bench_env")


def test_jobs_take_turns_in_rounds_and_each_gets_its_units():
    calls: list[tuple[str, int]] = []

    def job(name: str):
        return lambda n: calls.append((name, n))

    seconds = bench_env.interleaved_seconds({"a": (job("a"), 9), "b": (job("b"), 3)}, rounds=3)
    assert calls == [("a", 3), ("b", 1)] * 3  # A B A B A B: machine load hits both alike
    assert set(seconds) == {"a", "b"} and all(s >= 0.0 for s in seconds.values())


def test_a_job_with_fewer_units_than_rounds_still_runs_once_per_round():
    calls: list[int] = []
    bench_env.interleaved_seconds({"a": (calls.append, 2)}, rounds=4)
    assert calls == [1, 1, 1, 1]


def test_turn_parts_are_the_env_methods_and_fit_inside_the_turn():
    total, parts = bench_env.turn_parts({"duration_s": 20.0}, turns=120)  # 60 turns an episode: resets
    assert set(parts) == set(bench_env.PROFILED_PARTS)
    assert all(seconds > 0.0 for seconds in parts.values())  # each part ran (re-clustering at resets)
    assert sum(parts.values()) < total


def test_bench_dqn_times_the_env_alone_one_turn_per_step():
    bench_dqn = load_benchmark("bench_dqn")  # imports bench_env's random_turns, as when run
    alone = bench_dqn.EnvAlone()
    alone.learn(7)  # 7 turns of a 540-turn episode: no reset
    env = alone.env.unwrapped
    assert env._step_index * env.cfg.n_uavs + env._turn == 7


def test_spread_gives_the_median_and_range_of_the_per_round_ratios():
    bench_dqn = load_benchmark("bench_dqn")
    # steps/s ratio of A to B = B's time ÷ A's time, round by round: 0.5, 1.0, 2.0
    assert bench_dqn.spread([1.0, 2.0, 4.0], [2.0, 2.0, 2.0]) == "rounds: median 1.00, 0.50–2.00"


def test_env_time_inside_training_is_measured_and_the_env_left_as_it_was():
    bench_dqn = load_benchmark("bench_dqn")
    small = {"learning_starts": 10, "batch_size": 8, "train_freq": 1, "seed": 0, "device": "cpu"}
    model = bench_dqn.MaskedSharedDQN("MaskedDQNPolicy", gym.make("UAVNoma-v0"), **small)
    seconds = bench_dqn.env_seconds_in_training(model, 30)  # 20 of them trained
    env = model.get_env().envs[0].unwrapped
    assert 0.0 < seconds < 1.0
    assert "step" not in vars(env)  # the timer is gone: the class's step() again
    assert model.num_timesteps == 30
