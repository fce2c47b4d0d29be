"""Where a campaign's results lie, and how they are written and read back (MODEL.md §12.2).

A run (:class:`Run`: one figure × variant × seed of :data:`experiments.registry.RUNS`) lives in
``<results>/<figure>/<variant>/seed<k>/``:

==================  ==========================================================================
``spec.json``       what the run is (algorithm, overrides, budget, the exact train command)
``logs/``           rl-zoo3's log folder: checkpoints, final model, ``config.yml`` (not committed)
``worker.log``      the run's output (training progress, evaluation)
``eval_curve.csv``  evaluation throughput per checkpoint: episode, mean, one column per eval seed
``trace.csv``       R(t) of the final model on every evaluation episode (F3)
``trajectory_ep<E>.csv``  positions in the first evaluation episode with the episode-E model (F2)
``outage.csv``      F6 only: worst-user outage per (access, ρ, cluster size, draw)
``meta.json``       spec + wall times + versions
``DONE``            completion marker, written last (atomically): a run with it is skipped
``LOCK``            claim of a running run (``os.open(O_CREAT | O_EXCL)``): other processes skip it
``FAILED``          the last lines of a failed run's log (removed when the run is started again)
==================  ==========================================================================

``<results>/campaign_log.jsonl`` holds one line per campaign invocation. Every CSV goes through pandas;
the files a run writes are byte for byte what ``csv.writer`` wrote before (``\\r\\n`` line ends, each value
as ``str``), so committed results and fresh ones never differ in form. The read side,
:class:`Results`, is what the figures, the report and the metrics see of a results folder.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from experiments.registry import RunSpec, run_key

LOCK, DONE, FAILED, SPEC, META = "LOCK", "DONE", "FAILED", "spec.json", "meta.json"
CAMPAIGN_LOG = "campaign_log.jsonl"
EVAL_CURVE_CSV, TRACE_CSV, OUTAGE_CSV = "eval_curve.csv", "trace.csv", "outage.csv"
WORKER_LOG, LOGS = "worker.log", "logs"
TRAJECTORY_PREFIX = "trajectory_ep"
TRAJECTORY_COLUMNS = ("t_s", "kind", "index", "x_m", "y_m", "z_m", "serving")
OUTAGE_COLUMNS = ("access", "split_ratio", "cluster_size", "draw", "worst_user_outage")


def trajectory_name(episode: float) -> str:
    """``trajectory_ep<E>.csv``: F2's positions with the model saved after ``episode`` episodes."""
    return f"{TRAJECTORY_PREFIX}{episode:g}.csv"


# ---------------------------------------------------------------------- one run's folder
@dataclass(frozen=True)
class Run:
    """One seed of one :class:`~experiments.registry.RunSpec`: a folder of the results."""

    spec: RunSpec
    seed: int

    def folder(self, results: Path) -> Path:
        return results / self.spec.figure / self.spec.variant / f"seed{self.seed}"

    @property
    def name(self) -> str:
        return f"{self.spec.key}/seed{self.seed}"


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader sees the old file or the new one, never a part."""
    from sb3_sdqn.callbacks import atomic_save  # temp file, fsync, os.replace

    atomic_save(path, lambda file: file.write(text.encode()))


def read_spec(folder: Path) -> dict[str, Any]:
    """A run's ``spec.json``: what its worker does."""
    return json.loads((folder / SPEC).read_text())


def write_spec(folder: Path, spec: Mapping[str, Any]) -> None:
    write_atomic(folder / SPEC, json.dumps(spec, indent=2))


def read_meta(folder: Path) -> dict[str, Any]:
    """A finished run's ``meta.json`` (its spec, wall times, versions)."""
    return json.loads((folder / META).read_text())


def played_env_kwargs(folder: Path) -> dict[str, Any]:
    """The env a done run played: its recorded scenario (every field, ``meta.json``), else its
    ``env_kwargs``. Why not ``env_kwargs`` alone: they name only overrides, and a default may change."""
    meta = read_meta(folder)
    return dict(meta.get("scenario") or meta["env_kwargs"])


def remove_outputs(folder: Path) -> None:
    """Delete the evaluation files of an earlier, unfinished attempt (a run restarts from scratch)."""
    for stale in (
        EVAL_CURVE_CSV,
        TRACE_CSV,
        OUTAGE_CSV,
        *[p.name for p in folder.glob(f"{TRAJECTORY_PREFIX}*.csv")],
    ):
        with contextlib.suppress(FileNotFoundError):
            (folder / stale).unlink()


# ---------------------------------------------------------------------- locks and markers
def is_done(folder: Path) -> bool:
    return (folder / DONE).is_file()


def _lock_is_stale(lock: Path) -> bool:
    """A lock of this host whose process is gone (or an unreadable lock older than a minute)."""
    try:
        info = json.loads(lock.read_text())
        host, pid = info["host"], int(info["pid"])
    except FileNotFoundError:
        return True
    except (ValueError, KeyError, TypeError):
        with contextlib.suppress(FileNotFoundError):
            return time.time() - lock.stat().st_mtime > 60
        return True
    if host != socket.gethostname():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def claim(folder: Path, force: bool = False) -> bool:
    """Claim the run in ``folder``: True if this process now owns it (and must :func:`release` it).

    False if it is done, or locked by a live process (or, without ``force``, by another host).
    The lock file is created with ``O_CREAT | O_EXCL``: of several claimers exactly one wins.
    """
    folder.mkdir(parents=True, exist_ok=True)
    if is_done(folder):
        return False
    lock = folder / LOCK
    for attempt in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            if attempt == 0 and (force or _lock_is_stale(lock)):
                with contextlib.suppress(FileNotFoundError):
                    lock.unlink()
                continue
            return False
        with os.fdopen(fd, "w") as file:
            json.dump({"host": socket.gethostname(), "pid": os.getpid(), "time": time.time()}, file)
        if is_done(folder):  # finished by another process between the check and the claim
            release(folder)
            return False
        return True
    return False


def release(folder: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        (folder / LOCK).unlink()


def is_locked(folder: Path) -> bool:
    return (folder / LOCK).exists()


def write_meta(folder: Path, meta: Mapping[str, Any]) -> None:
    write_atomic(folder / META, json.dumps(meta, indent=2, default=str))


def mark_done(folder: Path, meta: Mapping[str, Any]) -> None:
    """Write ``meta.json``, then the ``DONE`` marker last (both atomically)."""
    write_meta(folder, meta)
    write_atomic(folder / DONE, f"{time.strftime('%Y-%m-%dT%H:%M:%S')}\n")


def mark_failed(folder: Path, detail: str) -> None:
    write_atomic(folder / FAILED, detail + "\n")


def clear_failed(folder: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        (folder / FAILED).unlink()


def worker_log_tail(folder: Path, lines: int = 5) -> list[str]:
    """The last ``lines`` lines of a run's ``worker.log`` (none if it has no log)."""
    log = folder / WORKER_LOG
    return log.read_text(errors="replace").splitlines()[-lines:] if log.is_file() else []


# ---------------------------------------------------------------------- CSV files of a run
def write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    """Write a table (atomically: a temp file, then ``os.replace``).

    Each value is written as ``str(value)`` (object columns: pandas infers no dtype, so an int stays
    ``0`` in a column of floats) with ``\\r\\n`` line ends: the bytes ``csv.writer`` wrote before.
    """
    tmp = path.with_name(f".{path.name}.tmp")
    table = pd.DataFrame(list(rows), columns=list(header), dtype=object)
    table.to_csv(tmp, index=False, lineterminator="\r\n")
    os.replace(tmp, path)


def eval_header(n: int, seeds: Sequence[int]) -> list[str]:
    """One column per evaluation episode: ``seed<s>``."""
    return [f"seed{s}" for s in seeds[:n]]


def write_eval_curve(
    folder: Path, rows: Iterable[Sequence[Any]], n_episodes: int, seeds: Sequence[int]
) -> None:
    """``eval_curve.csv``: per evaluation point, the episode, the mean and every episode's throughput."""
    header = ["episode", "mean_throughput_mb", *eval_header(n_episodes, seeds)]
    write_csv(folder / EVAL_CURVE_CSV, header, rows)


def write_trace(folder: Path, result: Any, step_s: float, seeds: Sequence[int]) -> None:
    """``trace.csv``: R(t) per time step (rows) of every evaluation episode (columns)."""
    n_episodes, n_steps = result.sum_rate_kbps.shape
    rows = [[round(t * step_s, 6), *result.sum_rate_kbps[:, t]] for t in range(n_steps)]
    write_csv(folder / TRACE_CSV, ["t_s", *eval_header(n_episodes, seeds)], rows)


def write_trajectory(folder: Path, episode: float, result: Any) -> None:
    write_csv(folder / trajectory_name(episode), TRAJECTORY_COLUMNS, result.trajectory)


def write_outage(folder: Path, rows: Iterable[Sequence[Any]]) -> None:
    write_csv(folder / OUTAGE_CSV, OUTAGE_COLUMNS, rows)


def read_rows(path: Path) -> list[dict[str, str]] | None:
    """The rows of a CSV as strings (what ``csv.DictReader`` gives: no type guessed); None if absent."""
    if not path.is_file():
        return None
    return pd.read_csv(path, dtype=str, keep_default_na=False).to_dict("records")


# ---------------------------------------------------------------------- the campaign log
def append_campaign_log(results: Path, entry: Mapping[str, Any]) -> None:
    with open(results / CAMPAIGN_LOG, "a") as file:
        file.write(json.dumps(entry) + "\n")


def read_campaign_log(results: Path) -> list[dict[str, Any]]:
    """Every invocation logged in ``<results>/campaign_log.jsonl`` (none if there is no log)."""
    path = results / CAMPAIGN_LOG
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


# ---------------------------------------------------------------------- reading a results folder
@dataclass(frozen=True)
class RunData:
    """One finished run: its metadata and evaluation files."""

    seed: int
    meta: dict[str, Any]
    folder: Path

    @property
    def curve(self) -> pd.DataFrame:
        return pd.read_csv(self.folder / EVAL_CURVE_CSV)

    @property
    def episodes(self) -> int:
        return int(self.meta["budget"]["episodes"])

    def table(self, name: str) -> pd.DataFrame | None:
        path = self.folder / name
        return pd.read_csv(path) if path.is_file() else None

    def trajectories(self) -> list[tuple[float, Path]]:
        """F2's trajectory files by checkpoint episode, earliest first."""
        files = [
            (float(p.stem[len(TRAJECTORY_PREFIX) :]), p)
            for p in self.folder.glob(f"{TRAJECTORY_PREFIX}*.csv")
        ]
        return sorted(files, key=lambda item: item[0])


@dataclass
class Results:
    """Every finished run under a results folder, by run key ``<figure>/<variant>``."""

    root: Path
    runs: dict[str, list[RunData]] = field(default_factory=dict)

    @classmethod
    def load(cls, root: Path) -> Results:
        found: dict[str, list[RunData]] = {}
        for done in sorted(root.glob(f"*/*/seed*/{DONE}")):
            folder = done.parent
            meta = read_meta(folder)
            key = run_key(meta["figure"], meta["variant"])
            found.setdefault(key, []).append(RunData(int(meta["seed"]), meta, folder))
        for runs in found.values():
            runs.sort(key=lambda r: r.seed)
        return cls(root, found)

    def get(self, key: str) -> list[RunData]:
        return self.runs.get(key, [])

    def other_budgets(self) -> dict[str, Results]:
        """Campaigns of other budgets kept inside this folder (``--results <root>/<budget name>``).

        Their runs sit one level deeper than this folder's own, so :meth:`load` never mixes them in; a
        folder counts only when it is named after the budget its runs were done with.
        """
        folders = (p for p in sorted(self.root.iterdir()) if p.is_dir()) if self.root.is_dir() else ()
        found = {p.name: Results.load(p) for p in folders if any(p.glob(f"*/*/seed*/{DONE}"))}
        return {
            name: results for name, results in found.items() if (results.budget() or {}).get("name") == name
        }

    def budget(self) -> dict[str, Any] | None:
        for runs in self.runs.values():
            return runs[0].meta["budget"]
        return None


# ---------------------------------------------------------------------- the report folder
@dataclass
class FigureInfo:
    """What the report needs to know about one written figure (``<docs>/figures/figures.json``)."""

    id: str
    title: str
    caption: str
    png: str
    csv: str
    runs: dict[str, int]
    """Run key → seeds found."""
    extra: dict[str, Any] = field(default_factory=dict)
