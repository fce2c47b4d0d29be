"""InfoMetricsCallback (read back from TensorBoard) and AtomicCheckpointCallback / latest_checkpoint."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from toy_envs import make_toy_env

from sb3_sdqn import (
    AtomicCheckpointCallback,
    InfoMetricsCallback,
    MaskedSharedDQN,
    atomic_save,
    latest_checkpoint,
)

METRICS = dict(
    step_keys=["step_index"],
    sum_keys=["rate_kbps"],
    count_keys=["even"],
    hist_keys=["sizes"],
    scale={"rate_kbps": 0.001},
    rename={"rate_kbps": "episode_throughput_mb"},
)


def make_model(env, **kwargs) -> MaskedSharedDQN:
    params = dict(learning_starts=10, batch_size=8, train_freq=1, policy_kwargs=dict(net_arch=[8]), seed=0)
    params.update(kwargs)
    return MaskedSharedDQN("MaskedDQNPolicy", env, **params)


def read_events(log_dir: Path) -> EventAccumulator:
    (run_dir,) = log_dir.iterdir()
    events = EventAccumulator(str(run_dir), size_guidance={"scalars": 0, "histograms": 0})
    events.Reload()
    return events


def scalars(events: EventAccumulator, tag: str) -> list[tuple[int, float]]:
    return [(e.step, pytest.approx(e.value)) for e in events.Scalars(tag)]


def test_info_metrics_reach_tensorboard_with_the_episode_values(tmp_path):
    env = make_vec_env(lambda: make_toy_env(max_steps=4, terminate=False), n_envs=1, seed=0)
    model = make_model(env, tensorboard_log=str(tmp_path))
    model.learn(12, callback=InfoMetricsCallback(**METRICS))  # 3 episodes of 4 steps
    events = read_events(tmp_path)
    tags = events.Tags()
    assert {"metrics/step_index", "metrics/episode_throughput_mb", "metrics/even"} <= set(tags["scalars"])
    assert "metrics/sizes" in tags["histograms"]
    # t = 1..4: mean t = 10/4 = 2.5 ; Σ 100·t kb/s = 1000 → ×0.001 = 1.0 ; even t ∈ {2, 4}: 2
    assert scalars(events, "metrics/step_index") == [(4, 2.5), (8, 2.5), (12, 2.5)]
    assert scalars(events, "metrics/episode_throughput_mb") == [(4, 1.0), (8, 1.0), (12, 1.0)]
    assert scalars(events, "metrics/even") == [(4, 2.0), (8, 2.0), (12, 2.0)]
    # sizes [t, 2t] over t = 1..4: 8 values, sum 10 + 20 = 30, min 1, max 8
    hist = events.Histograms("metrics/sizes")
    assert [h.step for h in hist] == [4, 8, 12]
    h = hist[0].histogram_value
    assert (h.num, h.sum, h.min, h.max) == (8, 30.0, 1.0, 8.0)


def test_info_metrics_track_each_env_separately(tmp_path):
    env = DummyVecEnv(
        [
            lambda: make_toy_env(max_steps=3, terminate=False),
            lambda: make_toy_env(max_steps=4, terminate=False),
        ]
    )
    model = make_model(env, tensorboard_log=str(tmp_path))
    model.learn(24, callback=InfoMetricsCallback(**METRICS))  # 12 steps of 2 envs
    events = read_events(tmp_path)
    # env 0 (3 steps) ends at steps 3, 6, 9, 12; env 1 (4 steps) at 4, 8, 12; num_timesteps = 2 × step.
    # mean t: 2.0 for env 0, 2.5 for env 1; both end at step 12 -> averaged: 2.25
    assert scalars(events, "metrics/step_index") == [
        (6, 2.0),
        (8, 2.5),
        (12, 2.0),
        (16, 2.5),
        (18, 2.0),
        (24, 2.25),
    ]
    # throughput: env 0 Σ 100·(1+2+3) = 600 kb/s -> 0.6 ; env 1 -> 1.0 ; both -> 0.8
    assert [v for _, v in scalars(events, "metrics/episode_throughput_mb")] == [0.6, 1.0, 0.6, 1.0, 0.6, 0.8]
    # both episodes' sizes go into the step-24 histogram: 6 + 8 values
    assert events.Histograms("metrics/sizes")[-1].histogram_value.num == 14


def test_info_metrics_reject_config_typos():
    with pytest.raises(ValueError, match="did you mean 'rate_kbps'"):
        InfoMetricsCallback(sum_keys=["rate_kbps"], scale={"rate_kpbs": 0.001})
    with pytest.raises(ValueError, match="more than one"):
        InfoMetricsCallback(step_keys=["rate_kbps"], sum_keys=["rate_kbps"])


def test_atomic_checkpoints_load_and_latest_skips_a_truncated_zip(tmp_path):
    env = make_vec_env(lambda: make_toy_env(), n_envs=1, seed=0)
    model = make_model(env)
    callback = AtomicCheckpointCallback(
        save_freq=10, save_path=str(tmp_path), name_prefix="sdqn", save_replay_buffer=True
    )
    model.learn(30, callback=callback)
    names = sorted(os.listdir(tmp_path))
    assert names == sorted(
        [f"sdqn_{n}_steps.zip" for n in (10, 20, 30)]
        + [f"sdqn_replay_buffer_{n}_steps.pkl" for n in (10, 20, 30)]
    )
    assert not [n for n in names if n.endswith(".tmp")]
    assert latest_checkpoint(tmp_path, "sdqn") == tmp_path / "sdqn_30_steps.zip"
    loaded = MaskedSharedDQN.load(latest_checkpoint(tmp_path, "sdqn"), env=env)
    loaded.load_replay_buffer(tmp_path / "sdqn_replay_buffer_30_steps.pkl")
    # SB3 calls callbacks before storing the step's transition: the step-30 buffer holds 29
    assert loaded.num_timesteps == 30 and loaded.replay_buffer.size() == 29

    # a newer checkpoint cut in half (what a SIGKILL mid-save leaves with plain SB3) and a stub are skipped
    data = (tmp_path / "sdqn_30_steps.zip").read_bytes()
    (tmp_path / "sdqn_40_steps.zip").write_bytes(data[: len(data) // 2])
    (tmp_path / "sdqn_50_steps.zip").write_bytes(b"PK\x03\x04")
    assert latest_checkpoint(tmp_path, "sdqn") == tmp_path / "sdqn_30_steps.zip"
    assert latest_checkpoint(tmp_path, "other") is None
    assert latest_checkpoint(tmp_path / "missing", "sdqn") is None


def test_atomic_save_keeps_the_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "model.zip"
    target.write_bytes(b"old")

    def failing(file):
        file.write(b"partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_save(target, failing)
    assert target.read_bytes() == b"old" and os.listdir(tmp_path) == ["model.zip"]
    atomic_save(target, lambda f: f.write(b"new"))
    assert target.read_bytes() == b"new" and os.listdir(tmp_path) == ["model.zip"]


KILLED_WRITER = """
import sys, time
from sb3_sdqn.callbacks import atomic_save
def slow(file):
    file.write(b"x" * 1000)
    file.flush()
    print("writing", flush=True)
    time.sleep(60)
atomic_save(sys.argv[1], slow)
"""


def test_sigkill_during_atomic_save_never_leaves_a_file_under_the_final_name(tmp_path):
    target = tmp_path / "sdqn_10_steps.zip"
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLED_WRITER, str(target)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "writing"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    time.sleep(0.05)
    assert not target.exists()
    leftovers = os.listdir(tmp_path)
    assert len(leftovers) == 1 and leftovers[0].endswith(".tmp")  # only the temp file
    assert latest_checkpoint(tmp_path, "sdqn") is None
    # the next run's checkpoint callback removes the killed run's temp file, and only that
    (tmp_path / "keep.tmp").write_bytes(b"not ours")
    callback = AtomicCheckpointCallback(save_freq=10, save_path=str(tmp_path), name_prefix="sdqn")
    callback.init_callback(make_model(make_vec_env(lambda: make_toy_env(), n_envs=1)))
    assert os.listdir(tmp_path) == ["keep.tmp"]
