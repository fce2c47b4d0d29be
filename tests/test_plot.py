"""``sb3_sdqn.plot`` (``make plot``): training curves from a real tiny run, and overlaid runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pytest
from stable_baselines3.common.logger import TensorBoardOutputFormat

from sb3_sdqn import plot

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "UAVNoma-v0"
EPISODE = 60  # turns: 20 s × 3 UAVs


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One real 4-episode training run (240 turns) with its log and TensorBoard folders."""
    base = tmp_path_factory.mktemp("plot")
    command = [
        *(sys.executable, "-m", "sb3_sdqn.train", "--algo", "sdqn", "--env", ENV_ID),
        *("--gym-packages", "envs"),  # no --conf-file: the installed zoo_configs/sdqn.yml
        *("-n", str(4 * EPISODE), "-params", "learning_starts:100", "--env-kwargs", "duration_s:20.0"),
        *("-f", str(base / "logs"), "-tb", str(base / "tb"), "--eval-freq", "-1", "--seed", "0"),
        *("--device", "cpu", "--num-threads", "1"),
    ]
    subprocess.run(command, cwd=ROOT, check=True, capture_output=True, timeout=300)
    return base


def test_plot_of_a_real_run(tiny_run: Path):
    """Both panels hold the run's 4 episodes: rewards as in monitor.csv, throughputs from TensorBoard."""
    out = tiny_run / "curves.png"
    data = plot.plot_training(out, tiny_run / "logs", "sdqn", ENV_ID, tiny_run / "tb", window=2)
    monitor = pd.read_csv(tiny_run / "logs" / "sdqn" / f"{ENV_ID}_1" / "0.monitor.csv", skiprows=1)
    assert list(data["reward"]) == [f"sdqn/{ENV_ID}_1"]
    np.testing.assert_allclose(data["reward"][f"sdqn/{ENV_ID}_1"], monitor["r"], rtol=1e-6)
    (throughput,) = data[plot.THROUGHPUT_TAG].values()
    assert len(throughput) == 4 and np.all(throughput > 0)  # one positive value (Mb) per episode
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (700, 800)  # 8 × 7 inches at 100 dpi
    assert image[..., :3].std() > 0.05  # something is drawn


def _fake_run(logs: Path, tb: Path, n: int, rewards: list[float], throughputs: list[float]) -> None:
    run = logs / "sdqn" / f"{ENV_ID}_{n}"
    run.mkdir(parents=True)
    frame = pd.DataFrame({"r": rewards, "l": EPISODE, "t": np.arange(1.0, len(rewards) + 1)})
    (run / "0.monitor.csv").write_text(
        '#{"t_start": 0.0, "env_id": "UAVNoma-v0"}\n' + frame.to_csv(index=False)
    )
    writer = TensorBoardOutputFormat(str(tb / ENV_ID / f"MaskedSharedDQN_{n}"))
    for episode, value in enumerate(throughputs, start=1):
        writer.write({plot.THROUGHPUT_TAG: value}, {plot.THROUGHPUT_TAG: None}, step=episode * EPISODE)
    writer.close()


def test_runs_are_overlaid_in_run_order(tmp_path: Path):
    """Runs 2 and 10 are two curves each, in numeric order, with every episode's value."""
    logs, tb = tmp_path / "logs", tmp_path / "tb"
    _fake_run(logs, tb, 10, [3.0, 4.0], [0.3, 0.4])
    _fake_run(logs, tb, 2, [1.0, 2.0, 5.0], [0.1, 0.2, 0.5])
    data = plot.plot_training(tmp_path / "out.png", logs, "sdqn", ENV_ID, tb, window=1)
    assert {k: v.tolist() for k, v in data["reward"].items()} == {
        f"sdqn/{ENV_ID}_2": [1.0, 2.0, 5.0],
        f"sdqn/{ENV_ID}_10": [3.0, 4.0],
    }
    assert list(data["reward"]) == [f"sdqn/{ENV_ID}_2", f"sdqn/{ENV_ID}_10"]
    throughput = {k: np.round(v, 6).tolist() for k, v in data[plot.THROUGHPUT_TAG].items()}
    assert throughput == {
        f"{ENV_ID}/MaskedSharedDQN_10": [0.3, 0.4],
        f"{ENV_ID}/MaskedSharedDQN_2": [0.1, 0.2, 0.5],
    }
    assert (tmp_path / "out.png").is_file()


def test_nothing_to_plot_is_an_error(tmp_path: Path):
    """An empty log folder: a ValueError naming what was looked for, and no image."""
    with pytest.raises(ValueError, match=r"no runs to plot: no .*sdqn/UAVNoma-v0_<n>/\*\.monitor\.csv"):
        plot.plot_training(tmp_path / "out.png", tmp_path, "sdqn", ENV_ID, tmp_path / "tb")
    assert not (tmp_path / "out.png").exists()
