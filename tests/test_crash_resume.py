"""Crash safety: SIGKILL a ``python -m sb3_sdqn.train`` run, then ``--trained-agent latest`` resumes it.

A killed run loses at most one checkpoint interval: every checkpoint on disk is complete (written to
a temp file, then ``os.replace``d), and the resume continues from the newest one with the same step
counter, ε / learning-rate schedule position and replay buffer. One run is killed between
checkpoints, one while a checkpoint zip is being written.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from stable_baselines3.common.utils import LinearSchedule

from sb3_sdqn import MaskedSharedDQN, latest_checkpoint, load_safe

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "UAVNoma-v0"
TOTAL = 1_200  # turns: the budget of the first run and of the resume (-n is the total)
SAVE_FREQ = 100
EPS = LinearSchedule(0.9, 0.0, 0.8333333333333334)  # zoo_configs/sdqn.yml's exploration
TRAIN = [
    *("-m", "sb3_sdqn.train", "--algo", "sdqn", "--env", ENV_ID, "--gym-packages", "envs"),
    *("--conf-file", "zoo_configs/sdqn.yml", "--seed", "0", "--device", "cpu", "--num-threads", "1"),
    *("--save-freq", str(SAVE_FREQ), "--save-replay-buffer", "--eval-freq", "-1", "-n", str(TOTAL)),
    *("--env-kwargs", "duration_s:20.0"),  # 60-turn episodes: the episode counter moves too
    *("-params", "learning_starts:50", "buffer_size:5000", "batch_size:16", "target_update_interval:100"),
]
# Stalls the write of the checkpoint zip named in argv[1] after its bytes are in the temp file.
STALLED_WRITE = """
import sys, time
import sb3_sdqn.callbacks as callbacks
real, target = callbacks.atomic_save, sys.argv.pop(1)
def atomic_save(path, write):
    if not str(path).endswith(target):
        return real(path, write)
    def stalled(file):
        write(file)
        file.flush()
        print("STALLED", path, flush=True)
        time.sleep(300)
    return real(path, stalled)
callbacks.atomic_save = atomic_save
from sb3_sdqn.train import main
main(sys.argv[1:])
"""


def _env() -> dict[str, str]:
    drop = {"MAKEFLAGS", "MFLAGS", "MAKELEVEL"}
    return {**{k: v for k, v in os.environ.items() if k not in drop}, "OMP_NUM_THREADS": "1"}


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL


def _checkpoints(run: Path) -> dict[int, Path]:
    found = {}
    for path in run.glob("rl_model_*_steps.zip"):
        if m := re.fullmatch(r"rl_model_(\d+)_steps\.zip", path.name):
            found[int(m.group(1))] = path
    return found


def _assert_every_checkpoint_loads(run: Path) -> dict[int, MaskedSharedDQN]:
    """Every checkpoint zip on disk loads (safe and SB3 load), at its step, with its replay buffer."""
    models = {}
    for steps, path in sorted(_checkpoints(run).items()):
        model = load_safe(path)
        assert isinstance(model, MaskedSharedDQN) and model.num_timesteps == steps
        trusted = MaskedSharedDQN.load(path)
        assert trusted.num_timesteps == steps and trusted.exploration_rate == model.exploration_rate
        trusted.load_replay_buffer(run / f"rl_model_replay_buffer_{steps}_steps.pkl")
        assert trusted.replay_buffer.size() > 0
        models[steps] = model
    return models


def _resume(logs: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, *TRAIN, "-f", str(logs), "--trained-agent", "latest"]
    return subprocess.run(cmd, cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300)


def _check_resumed(logs: Path, killed_at: int, result: subprocess.CompletedProcess) -> None:
    """The resume started at ``killed_at``'s checkpoint and trained on to TOTAL, schedules continuing."""
    assert result.returncode == 0, result.stderr[-3000:]
    first, resumed = logs / "sdqn" / f"{ENV_ID}_1", logs / "sdqn" / f"{ENV_ID}_2"
    assert f"Resuming from the latest checkpoint: {first}/rl_model_{killed_at}_steps.zip" in result.stdout
    assert (
        f"Loading checkpoint replay buffer {first}/rl_model_replay_buffer_{killed_at}_steps.pkl"
        in result.stdout
    )
    assert f"Resuming at step {killed_at} " in result.stdout

    before = load_safe(first / f"rl_model_{killed_at}_steps.zip")
    models = _assert_every_checkpoint_loads(resumed)
    assert sorted(models) == list(range(killed_at + SAVE_FREQ, TOTAL + 1, SAVE_FREQ))  # names continue
    final = MaskedSharedDQN.load(resumed / f"{ENV_ID}.zip", safe=True)
    assert final.num_timesteps == TOTAL  # the total budget, not killed_at + TOTAL

    step = killed_at + SAVE_FREQ
    after = models[step]
    # SB3 updates progress and ε after the step's callbacks: a checkpoint at M holds step M - 1's values,
    # exactly as in an uninterrupted run of TOTAL turns.
    progress = 1 - (step - 1) / TOTAL
    assert after._current_progress_remaining == pytest.approx(progress)  # learning-rate position
    assert after.exploration_rate == pytest.approx(EPS(progress))  # ε continues, not restarted at 0.9
    assert after.exploration_rate < before.exploration_rate
    assert after._episode_num > before._episode_num >= 1  # episodes continue from the checkpoint's
    # SB3 stores a step's transition and trains on it after the step's callbacks, so a checkpoint at N
    # holds N - 1 transitions and the gradient steps up to N - 1; the step in flight at the save is the
    # one turn a resume re-plays. From there on one gradient step and one transition per turn:
    assert after._n_updates == before._n_updates + SAVE_FREQ - 1
    buffer = MaskedSharedDQN.load(resumed / f"rl_model_{step}_steps.zip")
    buffer.load_replay_buffer(resumed / f"rl_model_replay_buffer_{step}_steps.pkl")
    assert buffer.replay_buffer.size() == (killed_at - 1) + (SAVE_FREQ - 1)  # the old buffer, continued


def test_sigkill_mid_run_then_resume_continues_from_the_newest_checkpoint(tmp_path: Path):
    logs = tmp_path / "logs"
    run = logs / "sdqn" / f"{ENV_ID}_1"
    proc = subprocess.Popen(
        [sys.executable, *TRAIN, "-f", str(logs)], cwd=ROOT, env=_env(), stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while latest_checkpoint(run) is None or latest_checkpoint(run).name != "rl_model_400_steps.zip":
            assert proc.poll() is None, proc.stderr.read()[-3000:]
            assert time.monotonic() < deadline, "no checkpoint at 400 steps within 120 s"
            time.sleep(0.01)
        _kill(proc)  # somewhere after step 400: mid-run, maybe mid-write of the next checkpoint
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (run / f"{ENV_ID}.zip").exists()  # it never finished
    killed_at = max(_assert_every_checkpoint_loads(run))
    assert killed_at >= 400 and latest_checkpoint(run) == run / f"rl_model_{killed_at}_steps.zip"
    _check_resumed(logs, killed_at, _resume(logs))


def test_sigkill_during_a_checkpoint_write_then_resume(tmp_path: Path):
    logs = tmp_path / "logs"
    run = logs / "sdqn" / f"{ENV_ID}_1"
    cmd = [sys.executable, "-c", STALLED_WRITE, "rl_model_300_steps.zip", *TRAIN[2:], "-f", str(logs)]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        for line in proc.stdout:  # training output until the stalled write announces itself
            if line.startswith("STALLED"):
                break
        else:
            pytest.fail(f"the run ended before the checkpoint write: {proc.stderr.read()[-3000:]}")
        _kill(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    temps = list(run.glob(".rl_model_300_steps.zip.*.tmp"))
    assert len(temps) == 1 and temps[0].stat().st_size > 0  # the bytes were there, under a temp name
    assert not (run / "rl_model_300_steps.zip").exists()  # never a half-written checkpoint
    assert sorted(_assert_every_checkpoint_loads(run)) == [100, 200]
    assert latest_checkpoint(run) == run / "rl_model_200_steps.zip"
    _check_resumed(logs, 200, _resume(logs))
