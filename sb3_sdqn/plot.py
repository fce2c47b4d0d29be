"""``python -m sb3_sdqn.plot`` (``make plot``): one's own training curves, several runs overlaid, as a PNG.

Two panels against the training episode:

- a TensorBoard scalar logged once per episode (default ``metrics/throughput_mb``, the episode throughput
  that the zoo YAMLs' ``InfoMetricsCallback`` writes), one curve per TensorBoard run under
  ``--tensorboard-log`` (``make train`` writes ``tb/<algo>/<env>/<Class>_<n>``);
- the episode reward, one curve per rl-zoo3 run folder ``<log-folder>/<algo>/<env>_<n>/`` (its
  ``*.monitor.csv``, read with SB3's ``load_results``).

The two are listed separately because nothing ties a TensorBoard run to a log folder (their counters
drift apart, e.g. on a resume, which continues the TensorBoard run but opens a new log folder). Each
curve is the per-episode value (faint) and its moving mean over ``--window`` episodes. rl-zoo3's own
``python -m rl_zoo3.plots.plot_train`` draws the reward only.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from stable_baselines3.common.monitor import LoadMonitorResultsError, load_results

THROUGHPUT_TAG = "metrics/throughput_mb"
Curves = dict[str, np.ndarray]
"""Run label -> one value per training episode, in episode order."""


def monitor_curves(log_folder: str | Path, algo: str, env_id: str) -> Curves:
    """Episode rewards of every rl-zoo3 run ``<log_folder>/<algo>/<env_id>_<n>/`` with a monitor file.

    Labels are ``<algo>/<env_id>_<n>``; runs are ordered by ``n``.
    """
    root = Path(log_folder) / algo
    runs = [p for p in root.glob(f"{env_id}_*") if p.is_dir() and p.name[len(env_id) + 1 :].isdigit()]
    curves: Curves = {}
    for run in sorted(runs, key=lambda p: int(p.name[len(env_id) + 1 :])):
        try:
            frame = load_results(str(run))  # every *.monitor.csv of the run, ordered by end time
        except LoadMonitorResultsError:
            continue
        curves[f"{algo}/{run.name}"] = frame["r"].to_numpy(dtype=float)
    return curves


def tensorboard_curves(tb_folder: str | Path, tag: str = THROUGHPUT_TAG) -> Curves:
    """Values of ``tag`` of every TensorBoard run (a folder with event files) under ``tb_folder``.

    One value per logged step, in step order: with ``InfoMetricsCallback`` one per episode. Labels are
    the run folders relative to ``tb_folder``; runs without ``tag`` are left out.
    """
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tb_folder = Path(tb_folder)
    runs = sorted({p.parent for p in tb_folder.rglob("events.out.tfevents.*")})
    curves: Curves = {}
    for run in runs:
        events = EventAccumulator(str(run), size_guidance={"scalars": 0})  # 0: keep every point
        events.Reload()
        if tag not in events.Tags()["scalars"]:
            continue
        scalars = sorted(events.Scalars(tag), key=lambda e: (e.step, e.wall_time))
        curves[run.relative_to(tb_folder).as_posix()] = np.array([e.value for e in scalars], dtype=float)
    return curves


def _panel(ax, curves: Curves, ylabel: str, window: int, missing: str) -> None:
    if not curves:
        ax.text(0.5, 0.5, missing, ha="center", va="center", transform=ax.transAxes, wrap=True)
    for i, (label, values) in enumerate(curves.items()):
        episodes = np.arange(1, len(values) + 1)
        color = f"C{i % 10}"
        mean = pd.Series(values).rolling(window, min_periods=1).mean().to_numpy()
        ax.plot(episodes, values, color=color, alpha=0.25, linewidth=0.8)
        ax.plot(episodes, mean, color=color, label=label)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if curves:
        ax.legend(fontsize="small")


def plot_training(
    out: str | Path,
    log_folder: str | Path,
    algo: str,
    env_id: str,
    tb_folder: str | Path | None = None,
    tag: str = THROUGHPUT_TAG,
    window: int = 10,
) -> dict[str, Curves]:
    """Draw the two panels (module docstring) into the PNG ``out``.

    :param out: image to write (its folder is created).
    :param log_folder: rl-zoo3's ``--log-folder``.
    :param algo: ``--algo`` of the runs.
    :param env_id: ``--env`` of the runs.
    :param tb_folder: ``--tensorboard-log`` of the runs; ``None``: no TensorBoard panel data.
    :param tag: the TensorBoard scalar of the upper panel.
    :param window: episodes of the moving mean (1: none).
    :return: the curves drawn: ``{tag: tensorboard_curves(...), "reward": monitor_curves(...)}``.
    :raises ValueError: on a window < 1, or when neither source has a run.
    """
    if int(window) < 1:
        raise ValueError(f"window={window!r}: expected an integer ≥ 1")
    data = {
        tag: tensorboard_curves(tb_folder, tag) if tb_folder is not None else {},
        "reward": monitor_curves(log_folder, algo, env_id),
    }
    if not any(data.values()):
        raise ValueError(
            f"no runs to plot: no {Path(log_folder) / algo / env_id}_<n>/*.monitor.csv"
            + (f" and no TensorBoard run with {tag!r} under {tb_folder}" if tb_folder is not None else "")
        )
    fig = Figure(figsize=(8, 7), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    ylabel = "episode throughput (Mb)" if tag == THROUGHPUT_TAG else tag
    _panel(top, data[tag], ylabel, int(window), f"no TensorBoard run with {tag!r} under {tb_folder}")
    _panel(bottom, data["reward"], "episode reward", int(window), f"no monitor files under {log_folder}")
    bottom.set_xlabel("training episode")
    bottom.xaxis.set_major_locator(MaxNLocator(integer=True))
    smoothing = f", moving mean over {window} episodes" if window > 1 else ""
    fig.suptitle(f"{algo} on {env_id}: training curves{smoothing}")
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    return data


def main(argv: Sequence[str] | None = None) -> None:
    """Command line of :func:`plot_training`; prints the runs drawn and the image's path."""
    parser = argparse.ArgumentParser(prog="sb3_sdqn.plot", description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", default="sdqn", help="--algo of the runs (default: %(default)s)")
    parser.add_argument("--env", default="UAVNoma-v0", help="--env of the runs (default: %(default)s)")
    parser.add_argument(
        "-f", "--log-folder", default="logs", help="rl-zoo3 log folder (default: %(default)s)"
    )
    parser.add_argument("-tb", "--tensorboard-log", default=None, help="TensorBoard folder of the runs")
    parser.add_argument("--tag", default=THROUGHPUT_TAG, help="TensorBoard scalar (default: %(default)s)")
    parser.add_argument("-w", "--window", type=int, default=10, help="moving-mean episodes (default: 10)")
    parser.add_argument("-o", "--out", default=None, help="PNG (default: <log-folder>/<algo>_training.png)")
    args = parser.parse_args(argv)
    out = Path(args.out or Path(args.log_folder) / f"{args.algo}_training.png")
    try:
        data = plot_training(
            out, args.log_folder, args.algo, args.env, args.tensorboard_log, args.tag, args.window
        )
    except ValueError as e:
        parser.exit(2, f"{parser.prog}: error: {e}\n")
    for name, curves in data.items():
        for label, values in curves.items():
            print(f"{name}: {label} ({len(values)} episodes)")
    print(f"Wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
