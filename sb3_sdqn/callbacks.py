"""Training callbacks: per-episode metrics from ``info`` dicts, and crash-safe checkpoints.

Both are generic (no UAV knowledge); what to log is configuration (e.g. an rl-zoo3 YAML
``callback:`` entry).
"""

from __future__ import annotations

import contextlib
import difflib
import glob
import os
import pickle
import re
import tempfile
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

# Histograms go to TensorBoard only: the text formats would print the whole array.
_HIST_EXCLUDE = ("stdout", "log", "json", "csv")


class InfoMetricsCallback(BaseCallback):
    """Aggregate ``info`` values over each episode and log them as ``<prefix>/<name>``.

    Why: SB3 logs only the episode reward and length; the paper's figures need domain quantities
    (throughput, QoS violations, cluster sizes) that the env reports per step in ``info``.

    Works with any number of envs: values are accumulated per env index from
    ``self.locals["infos"]`` and an env's episode is closed when ``self.locals["dones"]`` says so
    (its last ``info`` is included). Episodes ending at the same step are averaged.

    :param step_keys: info keys averaged over the steps of an episode (arrays: element mean).
    :param sum_keys: info keys summed over an episode (e.g. a rate, to get a throughput).
    :param count_keys: info keys counted over an episode (number of truthy values).
    :param hist_keys: info keys whose values over an episode are logged as one TensorBoard
        histogram (SB3's TensorBoard writer turns a tensor value into ``add_histogram``).
    :param scale: factor per info key applied to the episode value, e.g. ``{"sum_rate_kbps": 1e-3}``.
    :param rename: logged name per info key, e.g. ``{"sum_rate_kbps": "episode_throughput_mb"}``.
    :param prefix: tag prefix.
    :param dump: dump the logger at each episode end (one TensorBoard point per episode); if False,
        scalars are averaged with ``record_mean`` until SB3's next dump (``log_interval``).
    :param verbose: verbosity level.
    """

    def __init__(
        self,
        step_keys: Sequence[str] = (),
        sum_keys: Sequence[str] = (),
        count_keys: Sequence[str] = (),
        hist_keys: Sequence[str] = (),
        scale: Mapping[str, float] | None = None,
        rename: Mapping[str, str] | None = None,
        prefix: str = "metrics",
        dump: bool = True,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        self.step_keys, self.sum_keys = tuple(step_keys), tuple(sum_keys)
        self.count_keys, self.hist_keys = tuple(count_keys), tuple(hist_keys)
        all_keys = self.step_keys + self.sum_keys + self.count_keys + self.hist_keys
        repeated = sorted({k for k in all_keys if all_keys.count(k) > 1})
        if repeated:
            raise ValueError(
                f"keys {repeated} appear in more than one of step/sum/count/hist_keys; list each once"
            )
        for name, mapping in (("scale", scale or {}), ("rename", rename or {})):
            for key in mapping:
                if key not in all_keys:
                    near = difflib.get_close_matches(key, all_keys, n=1)
                    hint = f"; did you mean {near[0]!r}?" if near else ""
                    raise ValueError(
                        f"{name} key {key!r} is not one of the listed info keys {list(all_keys)}{hint}"
                    )
        self.scale = {k: float(v) for k, v in (scale or {}).items()}
        self.tags = {k: f"{prefix}/{(rename or {}).get(k, k)}" for k in all_keys}
        self.dump = dump

    def _init_callback(self) -> None:
        n_envs = self.training_env.num_envs
        self._step_sum = np.zeros((n_envs, len(self.step_keys)))
        self._step_n = np.zeros((n_envs, len(self.step_keys)))
        self._sum = np.zeros((n_envs, len(self.sum_keys)))
        self._count = np.zeros((n_envs, len(self.count_keys)))
        self._hist: list[list[list[np.ndarray]]] = [[[] for _ in self.hist_keys] for _ in range(n_envs)]

    def _on_step(self) -> bool:
        for i, info in enumerate(self.locals["infos"]):
            for j, key in enumerate(self.step_keys):
                if (value := info.get(key)) is not None:
                    self._step_sum[i, j] += value if np.isscalar(value) else np.mean(value)
                    self._step_n[i, j] += 1
            for j, key in enumerate(self.sum_keys):
                if (value := info.get(key)) is not None:
                    self._sum[i, j] += value if np.isscalar(value) else np.sum(value)
            for j, key in enumerate(self.count_keys):
                if (value := info.get(key)) is not None:
                    self._count[i, j] += np.count_nonzero(value)
            for j, key in enumerate(self.hist_keys):
                if (value := info.get(key)) is not None:
                    self._hist[i][j].append(np.ravel(value).astype(np.float64))
        ended = np.flatnonzero(self.locals["dones"])
        if len(ended):
            self._log_episodes(ended)
        return True

    def _log_episodes(self, ended: np.ndarray) -> None:
        """Record the finished envs' episode values (mean over envs ending now) and reset them."""
        scalars: dict[str, list[float]] = {}
        for i in ended:
            for j, key in enumerate(self.step_keys):
                if self._step_n[i, j] > 0:
                    scalars.setdefault(key, []).append(self._step_sum[i, j] / self._step_n[i, j])
            for keys, totals in ((self.sum_keys, self._sum), (self.count_keys, self._count)):
                for j, key in enumerate(keys):
                    scalars.setdefault(key, []).append(totals[i, j])
        for key, values in scalars.items():
            value = float(np.mean(values)) * self.scale.get(key, 1.0)
            (self.logger.record if self.dump else self.logger.record_mean)(self.tags[key], value)
        for j, key in enumerate(self.hist_keys):
            arrays = [a for i in ended for a in self._hist[i][j]]
            if arrays:
                values = np.concatenate(arrays) * self.scale.get(key, 1.0)
                self.logger.record(self.tags[key], th.as_tensor(values), exclude=_HIST_EXCLUDE)
        for i in ended:
            self._step_sum[i] = self._step_n[i] = self._sum[i] = self._count[i] = 0.0
            self._hist[i] = [[] for _ in self.hist_keys]
        if self.dump:
            self.logger.dump(step=self.num_timesteps)


def atomic_save(path: str | os.PathLike, write: Callable[[BinaryIO], Any]) -> Path:
    """Write a file so that ``path`` is either absent, its old content, or complete: never truncated.

    ``write(f)`` writes into a temp file in the same folder (so ``os.replace`` is an atomic rename
    on one file system); the file is flushed and fsynced, renamed over ``path``, then the folder is
    fsynced so the rename survives a power cut. On error the temp file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as file:
            write(file)
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    if hasattr(os, "O_DIRECTORY"):
        dir_fd = os.open(path.parent, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    return path


class AtomicCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback`` (same arguments) with atomic writes.

    Why: SB3 writes the zip in place, so a SIGKILL (cluster pre-emption, timeout) mid-save leaves a
    truncated zip under the final name, and a resume then loads garbage or crashes. Here every file
    goes through ``atomic_save``; the replay buffer and VecNormalize files are written before the
    model zip, so a complete zip implies complete companions. Use ``latest_checkpoint`` to resume.
    At start it removes the temp files a killed run left (``.<name_prefix>_*.tmp`` in ``save_path``).
    """

    def _init_callback(self) -> None:
        super()._init_callback()
        for stale in Path(self.save_path).glob(f".{glob.escape(self.name_prefix)}_*.tmp"):
            with contextlib.suppress(FileNotFoundError):
                stale.unlink()

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq != 0:
            return True
        if self.save_replay_buffer and getattr(self.model, "replay_buffer", None) is not None:
            path = atomic_save(
                self._checkpoint_path("replay_buffer_", extension="pkl"), self.model.save_replay_buffer
            )  # type: ignore[attr-defined]
            if self.verbose >= 2:
                print(f"Saving model replay buffer checkpoint to {path}")
        vec_normalize = self.model.get_vec_normalize_env()
        if self.save_vecnormalize and vec_normalize is not None:
            # same bytes as VecNormalize.save(path), which only accepts a path
            path = atomic_save(
                self._checkpoint_path("vecnormalize_", extension="pkl"),
                lambda f: pickle.dump(vec_normalize, f),
            )
            if self.verbose >= 2:
                print(f"Saving model VecNormalize to {path}")
        path = atomic_save(self._checkpoint_path(extension="zip"), self.model.save)
        if self.verbose >= 2:
            print(f"Saving model checkpoint to {path}")
        return True


def _is_complete_zip(path: Path) -> bool:
    """True if ``path`` is a readable zip with an SB3 ``data`` entry and no CRC error."""
    try:
        with zipfile.ZipFile(path) as archive:
            return "data" in archive.namelist() and archive.testzip() is None
    except (zipfile.BadZipFile, OSError, EOFError):
        return False


def latest_checkpoint(folder: str | os.PathLike, name_prefix: str = "rl_model") -> Path | None:
    """Newest complete model checkpoint ``<name_prefix>_<steps>_steps.zip`` in ``folder``, or None.

    Newest = most steps. Truncated or corrupt zips (e.g. written by plain SB3 and killed) are skipped.
    """
    pattern = re.compile(rf"{re.escape(name_prefix)}_(\d+)_steps\.zip")
    folder = Path(folder)
    if not folder.is_dir():
        return None
    found = [(int(m.group(1)), p) for p in folder.iterdir() if (m := pattern.fullmatch(p.name))]
    for _, path in sorted(found, reverse=True):
        if _is_complete_zip(path):
            return path
    return None
