"""The results campaign: every run behind the figures F1–F7 and the claims table T1 (MODEL.md §11, §12).

``python -m experiments.campaign --budget paper --seeds 5 -j 2`` trains and evaluates every run of
:data:`experiments.registry.RUNS` that is not finished yet. A run is one (figure, variant, seed) and
lives in ``<results>/<figure>/<variant>/seed<k>/`` (the files: :mod:`experiments.results`).

Both regimes (MODEL.md §13) are in the run table: ``--only F1_paper,F2_paper,F3_paper,F5_paper,T1_paper``
selects the paper regime's runs (``<figure>/<variant>@paper``, seed s on scenario 1000 + s), ``--only
F1,F3,F5,T1`` the generalization regime's.

This module only schedules and runs: what the runs are is :mod:`experiments.registry`, the folder
layout, markers and locks are :mod:`experiments.results`, and how a run's training is launched
(``python -m sb3_sdqn.train`` arguments, ``spec.json``) is :mod:`experiments.launch`. Training goes
through ``sb3_sdqn.train.main`` (what ``make train`` / ``python -m sb3_sdqn.train`` run) with rl-zoo3's
own flags; evaluation is :mod:`experiments.evaluation` on the saved checkpoints. There is no second
training loop. ``python -m experiments.campaign --worker <run folder>`` redoes one run by hand.

Concurrency: ``-j N`` keeps N runs in flight (one core and one torch thread each) on a backend:

- ``--backend local`` (the default): N long-lived worker processes on this machine, each writing its
  run's folder itself. Several campaign processes (or machines sharing the folder) may run at the same
  time: each run is claimed with an exclusive lock file, so no run is done twice. A lock left by a
  killed campaign on this host (its pid is gone) is broken automatically; one from another host needs
  ``--force``. A worker process that dies fails its run (``FAILED``); the next campaign redoes it.
- ``--backend ray [--address auto|<host:port>|ray://<host:port>]``: every run is a Ray task
  (``num_cpus=1``) on a local Ray instance of N CPUs (no ``--address``) or on an existing cluster. The
  task does the run in a private temporary folder of whichever node runs it and returns the run's files
  (result CSVs, ``worker.log``, rl-zoo3's ``logs/`` with the kept model zips, ``meta.json``) to this
  process, the driver, which writes them into the run's folder and writes ``DONE`` itself, last. So the
  workers need no access to the results folder (no shared filesystem), and a run is done only once its
  files are here. Chosen over running the worker on a shared folder because it is the same code path on
  one machine and on a cluster, and a worker that dies half-way cannot leave anything in the results: a
  task whose worker process dies (killed, out of memory, node lost) is retried by Ray
  (:data:`RAY_MAX_RETRIES` times), a Python error in the run is not retried and fails the run as with the
  local pool. The lock-file protocol is the local pool's: Ray workers never see a lock, the driver alone
  claims each run with one (so a Ray campaign and local ones may share a folder on the driver's
  machine). Every node needs this project installed (``pip install 'sb3-sdqn[cluster]'``, the same
  version); ``spec.json`` and ``meta.json`` name the driver's folder, the run's ``logs/*/args.yml``
  (rl-zoo3's) the node's temporary one.

Ctrl-C or SIGTERM stops the workers (cancels the Ray tasks) and frees their runs; an unfinished run
restarts from scratch next time (a paper-budget run is minutes long).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib.util
import json
import os
import platform
import shutil
import signal
import socket
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from experiments.launch import (
    make_spec_json,
    run_env_kwargs,
    run_hyperparameters,
    run_scenario,
    train_command,
)
from experiments.registry import (
    DIAGNOSTIC_SEEDS,
    ENV_ID,
    F2_FRACTIONS,
    FIGURE_RUNS,
    FIGURES,
    FINAL_FRACTION,
    ROOT,
    RUNS,
    Budget,
    RunSpec,
    budget_for,
)
from experiments.results import (
    DONE,
    LOGS,
    META,
    SPEC,
    WORKER_LOG,
    Run,
    append_campaign_log,
    claim,
    clear_failed,
    is_done,
    is_locked,
    mark_done,
    mark_failed,
    read_meta,
    read_spec,
    release,
    remove_outputs,
    worker_log_tail,
    write_eval_curve,
    write_meta,
    write_outage,
    write_spec,
    write_trace,
    write_trajectory,
)

PROGRESS_REFRESH_S = 10.0
"""The campaign's progress bar (stderr) is redrawn at least this often."""
BACKENDS = ("local", "ray")
"""Where the runs execute: this machine's process pool, or Ray tasks (``--backend``)."""
RAY_MAX_RETRIES = 2
"""A Ray task whose worker process dies is retried this many times before its run fails."""
WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
"""Every worker's environment: one thread each (set before torch is imported), unbuffered logs."""


# ---------------------------------------------------------------------- choosing runs
def seeds_of(spec: RunSpec, n_seeds: int, n_f4_seeds: int) -> range:
    diagnostic = range(min(n_seeds, DIAGNOSTIC_SEEDS))
    return {"main": range(n_seeds), "f4": range(n_f4_seeds), "diagnostic": diagnostic, "one": range(1)}[
        spec.seeds
    ]


def select_runs(
    figures: Iterable[str] | None,
    budget: Budget,
    n_seeds: int,
    n_f4_seeds: int,
    variants: Iterable[str] | None = None,
) -> list[Run]:
    """The runs the given figures need (all figures: ``None``), optionally only some ``variants``.

    Seed-major order (every variant's seed 0, then every seed 1, ...): a campaign stopped part-way
    leaves every variant with about the same number of seeds, so the claims can already be compared.
    """
    figures = list(FIGURES if figures is None else figures)
    unknown = [f for f in figures if f not in FIGURE_RUNS]
    if unknown:
        raise ValueError(f"figures {unknown} are invalid: expected some of {list(FIGURES)}")
    keys = {key for f in figures for key in FIGURE_RUNS[f]}
    specs = [s for s in RUNS if s.key in keys and (s.smoke or not budget.smoke_only)]
    if variants is not None:
        wanted = set(variants)
        unknown = wanted - {s.variant for s in RUNS}
        if unknown:
            raise ValueError(
                f"variants {sorted(unknown)} are invalid: expected some of {[s.variant for s in RUNS]}"
            )
        absent = wanted - {s.variant for s in specs}
        if absent:  # e.g. "circular" with F5_paper, whose variant is "circular@paper"
            raise ValueError(
                f"variants {sorted(absent)} are not run by figures {figures}: "
                f"expected some of {sorted({s.variant for s in specs})}"
            )
        specs = [s for s in specs if s.variant in wanted]
    runs = [Run(spec, seed) for spec in specs for seed in seeds_of(spec, n_seeds, n_f4_seeds)]
    return sorted(runs, key=lambda run: run.seed)  # stable: table order within a seed


# ---------------------------------------------------------------------- the worker (one run, own process)
def checkpoint_zips(log_folder: Path, algo: str, turns: int, episodes: int) -> dict[float, Path]:
    """Training episode → model zip: every checkpoint, plus the final model if no checkpoint has its step."""
    import re

    runs = sorted(log_folder.glob(f"{algo}/{ENV_ID}_*"))
    if len(runs) != 1:
        raise RuntimeError(f"expected one rl-zoo3 run folder under {log_folder}/{algo}, found {runs}")
    run = runs[0]
    pattern = re.compile(r"rl_model_(\d+)_steps\.zip")
    points = {int(m.group(1)) / turns: p for p in run.iterdir() if (m := pattern.fullmatch(p.name))}
    final = run / f"{ENV_ID}.zip"
    if not final.is_file():
        raise RuntimeError(f"{final} missing: training did not finish")
    last = max(points, default=0.0)
    if last < episodes:  # the budget is not a multiple of the checkpoint interval
        points[float(episodes)] = final
    return dict(sorted(points.items()))


def check_trained_env(log_folder: Path, algo: str, env_kwargs: Mapping[str, Any]) -> None:
    """The env rl-zoo3 trained on (its saved ``config.yml``) must be the one the evaluation builds."""
    (config,) = log_folder.glob(f"{algo}/{ENV_ID}_*/{ENV_ID}/config.yml")
    from sb3_sdqn.cli_checks import read_run_yaml  # no object construction: the folder may be shared

    saved = dict(read_run_yaml(config))  # rl-zoo3 writes an OrderedDict
    trained = dict(saved.get("env_kwargs") or {})
    if trained != dict(env_kwargs):
        raise RuntimeError(
            f"{config}: trained env_kwargs {trained} differ from the evaluated {dict(env_kwargs)}"
        )


def _select_eval_points(
    points: Mapping[float, Path], episodes: int, which: str
) -> tuple[list[float], list[float]]:
    """Episodes to evaluate (all, or the final sixth), and F2's: the nearest to 1/3 and 5/6 of the budget."""
    available = sorted(points)
    f2 = sorted({min(available, key=lambda e, f=f: (abs(e - f * episodes), e)) for f in F2_FRACTIONS})
    if which == "final":
        return [e for e in available if e > FINAL_FRACTION * episodes + 1e-9] or available[-1:], f2
    return available, f2


def _eval_seeds(budget: Mapping[str, Any]) -> tuple[int, ...]:
    """The episode seeds of a budget (``spec.json``'s ``budget``): its ``eval_set``."""
    from experiments.evaluation import EVAL_SETS

    return EVAL_SETS[budget.get("eval_set", "evaluation")]


def _evaluate_trained(folder: Path, spec: dict[str, Any]) -> dict[str, Any]:
    from envs.uav_noma.config import ScenarioConfig
    from experiments.evaluation import evaluate, load_model

    budget = spec["budget"]
    log_folder = folder / LOGS
    check_trained_env(log_folder, spec["algo"], spec["env_kwargs"])
    points = checkpoint_zips(log_folder, spec["algo"], spec["turns_per_episode"], budget["episodes"])
    chosen, f2_episodes = _select_eval_points(points, budget["episodes"], spec["eval_points"])
    f2_episodes = f2_episodes if spec["record_f2"] else []
    n_episodes, step_s = budget["n_eval_episodes"], ScenarioConfig.from_mapping(spec["env_kwargs"]).step_s
    seeds = _eval_seeds(budget)
    rows = []
    for episode in sorted(set(chosen) | set(f2_episodes)):
        record = episode in f2_episodes
        model = load_model(points[episode], spec["algo"])
        result = evaluate(model, spec["env_kwargs"], n_episodes, record_trajectory=record, seeds=seeds)
        if record:
            write_trajectory(folder, episode, result)
        if episode in chosen:
            rows.append([episode, float(result.throughput_mb.mean()), *result.throughput_mb])
            print(f"  episode {episode:g}: {result.throughput_mb.mean():.3f} Mb", flush=True)
        if episode == chosen[-1]:
            write_trace(folder, result, step_s, seeds)
    write_eval_curve(folder, rows, n_episodes, seeds)
    return {
        "checkpoints": len(points),
        "f2_episodes": f2_episodes,
        "keep": [str(points[e]) for e in f2_episodes],
    }


def _prune_checkpoints(folder: Path, keep: Iterable[str]) -> None:
    """Delete checkpoints no figure needs (the final model and F2's stay)."""
    keep = {Path(k).resolve() for k in keep}
    for path in (folder / LOGS).glob("*/*/rl_model_*_steps.zip"):
        if path.resolve() not in keep:
            path.unlink()


def _evaluate_scripted(folder: Path, spec: dict[str, Any]) -> dict[str, Any]:
    from envs.uav_noma.config import ScenarioConfig
    from experiments.evaluation import evaluate

    n_episodes, seeds = spec["budget"]["n_eval_episodes"], _eval_seeds(spec["budget"])
    result = evaluate(spec["algo"], spec["env_kwargs"], n_episodes, scripted_seed=spec["seed"], seeds=seeds)
    write_eval_curve(
        folder, [[0, float(result.throughput_mb.mean()), *result.throughput_mb]], n_episodes, seeds
    )
    write_trace(folder, result, ScenarioConfig.from_mapping(spec["env_kwargs"]).step_s, seeds)
    return {}


def _simulate_outage(folder: Path, spec: dict[str, Any]) -> dict[str, Any]:
    import numpy as np

    from envs.uav_noma.config import ScenarioConfig
    from experiments.outage import CLUSTER_SIZES, worst_user_outage

    cfg = ScenarioConfig()
    budget = spec["budget"]
    rows = []
    for access, ratios in (("noma", cfg.split_ratios), ("oma", (0.5,))):
        rng = np.random.default_rng(spec["seed"])  # same draws for NOMA and the OMA control
        outage = worst_user_outage(
            rng, cfg, CLUSTER_SIZES, ratios, budget["outage_draws"], budget["outage_fading"], access=access
        )
        for i, rho in enumerate(ratios):
            for j, n in enumerate(CLUSTER_SIZES):
                rows += [[access, rho, n, d, outage[i, j, d]] for d in range(outage.shape[-1])]
    write_outage(folder, rows)
    return {"cluster_sizes": list(CLUSTER_SIZES)}


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for package in ("torch", "stable-baselines3", "sb3-contrib", "rl-zoo3", "gymnasium", "numpy", "scipy"):
        with contextlib.suppress(PackageNotFoundError):
            out[package] = version(package)
    return out


def worker(folder: Path) -> None:
    """Do the run described by ``folder/spec.json``: train (via ``sb3_sdqn.train``), evaluate, mark done."""
    spec = read_spec(folder)
    started = time.time()
    meta: dict[str, Any] = {**spec, "host": socket.gethostname(), "started": started, "versions": _versions()}
    remove_outputs(folder)
    if spec["kind"] == "train":
        import shutil

        import torch

        torch.set_num_threads(1)  # the paper's network is tiny: one thread is fastest (and -j shares cores)
        shutil.rmtree(folder / "logs", ignore_errors=True)  # an interrupted run restarts from scratch
        from sb3_sdqn.train import run as train_run

        print(spec["train_command"], flush=True)
        cwd = os.getcwd()
        os.chdir(ROOT)  # the conf-file path is relative to the repository, as in `make train`
        t0 = time.time()  # training only: imports are paid once per worker process
        try:
            train_run(**spec["train"])
        finally:
            os.chdir(cwd)
        meta["train_wall_s"] = time.time() - t0
        t0 = time.time()
        info = _evaluate_trained(folder, spec)
        meta["eval_wall_s"] = time.time() - t0
        if not spec.get("keep_checkpoints"):
            _prune_checkpoints(folder, info.pop("keep"))
        meta.update(info)
    elif spec["kind"] == "scripted":
        meta.update(_evaluate_scripted(folder, spec))
        meta["eval_wall_s"] = time.time() - started
    elif spec["kind"] == "outage":
        meta.update(_simulate_outage(folder, spec))
    else:
        raise ValueError(f"kind={spec['kind']!r} is invalid: expected train, scripted or outage")
    meta["finished"] = time.time()
    meta["wall_s"] = meta["finished"] - started
    mark_done(folder, meta)


# ---------------------------------------------------------------------- the campaign (parent)
@dataclass
class Outcome:
    run: Run
    status: str  # done | skipped | locked | failed
    wall_s: float = 0.0
    detail: str = ""


def _check_budget(folder: Path, budget: Budget) -> None:
    meta = read_meta(folder)
    # A field Budget gained after the run was made (e.g. eval_set) had its default then.
    defaults = {f.name: f.default for f in dataclasses.fields(Budget) if f.default is not dataclasses.MISSING}
    recorded = {**defaults, **meta["budget"]} if isinstance(meta.get("budget"), dict) else None
    if recorded != budget.as_dict():
        raise SystemExit(
            f"{folder} was done with budget {meta.get('budget', {}).get('name')!r}, not {budget.name!r}: "
            "use another --results folder for another budget (results of two budgets never mix)"
        )


def scenario_changes(run: Run, budget: Budget, results: Path) -> dict[str, tuple[Any, Any]]:
    """What a done run was made with that the code now resolves otherwise: ``{field: (recorded, now)}``
    for its scenario's fields and ``{"hyperparameter <key>": …}`` for its hyperparameters; empty when
    they agree.

    A scenario field only one side has is not compared (a new field's default keeps the old behaviour;
    a removed one no longer exists); a hyperparameter only one side has is a change (``None`` on the
    other: rl-zoo3 passes every key to the algorithm). A run that recorded no scenario (made before runs
    recorded one: see ``--record-scenario``) or no hyperparameters (made before 2026-12-22) is not
    compared on it.
    """
    meta = read_meta(run.folder(results))
    changes: dict[str, tuple[Any, Any]] = {}
    if (recorded := meta.get("scenario")) is not None:
        now = run_scenario(run_env_kwargs(run.spec, budget, run.seed))
        same = sorted(recorded.keys() & now.keys())
        changes.update({k: (recorded[k], now[k]) for k in same if recorded[k] != now[k]})
    if (used := meta.get("hyperparameters")) is not None:
        today = run_hyperparameters(run.spec, budget) or {}
        for key in sorted(used.keys() | today.keys()):
            if used.get(key) != today.get(key):
                changes[f"hyperparameter {key}"] = (used.get(key), today.get(key))
    return changes


def _done_runs(
    runs: Sequence[Run], budget: Budget, results: Path
) -> tuple[set[Path], dict[str, tuple[Run, dict[str, tuple[Any, Any]]]]]:
    """The folders of the done runs, and the stale ones (by name: the run and its changes); SystemExit on
    another budget (results of two budgets never mix)."""
    finished, stale = set(), {}
    for run in runs:
        if is_done(run.folder(results)):
            _check_budget(run.folder(results), budget)
            changes = scenario_changes(run, budget, results)
            if changes:
                stale[run.name] = (run, changes)
            else:
                finished.add(run.folder(results))
    return finished, stale


def _stale_message(stale: Mapping[str, tuple[Run, Mapping[str, tuple[Any, Any]]]], results: Path) -> str:
    run, changes = next(iter(stale.values()))
    fields = ", ".join(f"{k} {old!r} → {new!r}" for k, (old, new) in changes.items())
    return (
        f"{len(stale)} done run(s) in {results} were made with another scenario or other hyperparameters "
        f"than the code gives them now, e.g. {run.name}: {fields}. Their results are stale: pass "
        "--rerun-stale to redo them (each folder is replaced when its run restarts), or move them out of "
        "the results folder"
    )


def record_scenarios(runs: Sequence[Run], budget: Budget, results: Path) -> int:
    """Write the resolved scenario of its ``env_kwargs`` into every done run's ``meta.json`` that has none.

    For runs made before runs recorded their scenario: it asserts they ran with today's defaults, so
    use it before a default changes, never after (a YAML's ``env_kwargs`` changed since then still shows:
    the run's own ``env_kwargs`` are resolved). Returns how many runs were written.
    """
    written = 0
    for run in runs:
        folder = run.folder(results)
        if not is_done(folder):
            continue
        meta = read_meta(folder)
        if "scenario" in meta:
            continue
        _check_budget(folder, budget)
        meta["scenario"] = run_scenario(meta["env_kwargs"])  # the env it ran, with today's defaults
        meta["scenario_recorded"] = "after the run (python -m experiments.campaign --record-scenario)"
        write_meta(folder, meta)
        written += 1
    return written


COMMAND_KEYS = ("env_kwargs", "train", "train_argv", "train_command")
"""What :func:`refresh_commands` rewrites in a done run's ``spec.json``: its env and how to train it."""


def refresh_commands(runs: Sequence[Run], budget: Budget, results: Path) -> int:
    """Give every done run whose scenario is today's the training command that reproduces it today.

    Why: a default that changed under a pin (the generalization regime's start, MODEL.md §13.2) leaves
    the scenario as it was, but the stored command, which names only overrides, would now train another.
    Only the keys of :data:`COMMAND_KEYS` in ``spec.json`` change (the report prints its command; the
    worker is done with it); a stale run is refused (rerun it instead), one without a recorded scenario
    skipped. Returns how many runs were written.
    """
    written = 0
    for run in runs:
        folder = run.folder(results)
        if not is_done(folder) or "scenario" not in read_meta(folder):
            continue
        _check_budget(folder, budget)
        changes = scenario_changes(run, budget, results)
        if changes:
            raise SystemExit(_stale_message({run.name: (run, changes)}, results))
        spec, today = read_spec(folder), make_spec_json(run, budget, results)
        if spec.get("env_kwargs") == today["env_kwargs"] and _argv_here(spec) == _argv_here(today):
            continue
        spec.update({k: today[k] for k in COMMAND_KEYS if k in today})
        write_spec(folder, spec)
        written += 1
    return written


def _argv_here(spec: Mapping[str, Any]) -> list[str]:
    """A spec's training argv without its log folder (which names the machine that ran it)."""
    argv = list(spec.get("train_argv", []))
    return argv[: argv.index("-f")] + argv[argv.index("-f") + 2 :] if "-f" in argv else argv


def _pool_init() -> None:
    os.chdir(ROOT)  # conf-file paths are relative to the repository, as in `make train`


def _pool_task(folder: str) -> bool:
    """Run :func:`worker` in a pool process with its stdout and stderr (C level too) in ``worker.log``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    ok = False
    with open(Path(folder) / WORKER_LOG, "w") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            worker(Path(folder))
            ok = True
        except (Exception, SystemExit):  # sb3_sdqn.train reports a failure as SystemExit(code)
            traceback.print_exc()
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
    return ok


def _start(run: Run, budget: Budget, results: Path, force: bool, keep_checkpoints: bool) -> Path | None:
    """Claim ``run`` and write its ``spec.json``; None if it is done or someone else holds it."""
    folder = run.folder(results)
    if is_done(folder) or not claim(folder, force=force):
        return None
    try:
        spec = make_spec_json(run, budget, results)
        spec["keep_checkpoints"] = keep_checkpoints
        write_spec(folder, spec)
        clear_failed(folder)
    except BaseException:
        release(folder)
        raise
    return folder


def _finish(run: Run, folder: Path, ok: bool, wall_s: float, error: str = "") -> Outcome:
    try:
        if ok and is_done(folder):
            return Outcome(run, "done", wall_s)
        detail = "\n".join([error, *worker_log_tail(folder)]).strip()
        mark_failed(folder, detail)
        return Outcome(run, "failed", wall_s, detail.replace("\n", "\n    "))
    finally:
        release(folder)


class Backend(Protocol):
    """Where runs execute: :meth:`submit` a claimed run's folder (its ``spec.json`` written), wait on the
    future it gives, then :meth:`result` says whether the run is done (its ``DONE`` written) and why not."""

    def submit(self, folder: Path) -> Future: ...

    def result(self, future: Future) -> tuple[bool, str]: ...

    def close(self, interrupted: bool) -> None: ...


def check_backend(backend: str, address: str | None = None) -> None:
    """Reject a backend this process cannot use, before any work: a ValueError naming the bad value."""
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r} is invalid: expected one of {list(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ValueError(
            f"address={address!r} is invalid with backend={backend!r}: an address is a Ray cluster's, "
            "expected backend 'ray' (or no address)"
        )
    if address is not None and not address.strip():
        raise ValueError(f"address={address!r} is invalid: expected 'auto', '<host>:<port>' or 'ray://...'")
    if backend == "ray" and importlib.util.find_spec("ray") is None:
        raise ValueError(
            "backend='ray' is invalid here: ray is not installed; expected "
            "`pip install 'sb3-sdqn[cluster]'` (ray==2.60.0) or backend 'local'"
        )


def make_backend(backend: str, jobs: int, address: str | None = None) -> Backend:
    check_backend(backend, address)
    return _RayPool(jobs, address) if backend == "ray" else _LocalPool(jobs)


class _LocalPool:
    """``jobs`` long-lived, spawned worker processes; a dead one is replaced by a fresh pool."""

    def __init__(self, jobs: int) -> None:
        import multiprocessing

        self.jobs = jobs
        self.context = multiprocessing.get_context("spawn")
        self.executor = self._new()

    def _new(self) -> Any:
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=self.context, initializer=_pool_init)

    def submit(self, folder: Path) -> Future:
        return self.executor.submit(_pool_task, str(folder))

    def result(self, future: Future) -> tuple[bool, str]:
        from concurrent.futures.process import BrokenProcessPool

        try:
            return future.result(), ""
        except BrokenProcessPool as exc:  # a worker died (killed, out of memory): start afresh
            self.executor.shutdown(wait=False, cancel_futures=True)
            self.executor = self._new()
            return False, f"worker process died: {exc}"

    def close(self, interrupted: bool) -> None:
        if interrupted:  # stop this campaign's own worker processes
            for process in list(getattr(self.executor, "_processes", {}).values()):
                process.terminate()
        self.executor.shutdown(wait=not interrupted, cancel_futures=True)


def _relocated(spec: Mapping[str, Any], folder: Path) -> dict[str, Any]:
    """``spec`` with its training logs in ``folder/logs`` (the run's folder is elsewhere: on the driver)."""
    if spec["kind"] != "train":
        return dict(spec)
    old, new = spec["train"]["log_folder"], str(folder / LOGS)
    argv = [new if arg == old else arg for arg in spec["train_argv"]]
    train = {**spec["train"], "log_folder": new}
    return {**spec, "train": train, "train_argv": argv, "train_command": train_command(argv)}


def detached_task(spec: Mapping[str, Any]) -> tuple[bool, dict[str, bytes]]:
    """Do the run ``spec`` in a temporary folder; its files (relative path → bytes) and whether it is done.

    What a Ray task runs, on any node: the worker of the local pool (:func:`_pool_task`), in a folder of
    its own, so the node needs no access to the results folder.
    """
    os.environ.update(WORKER_ENV)
    os.environ.setdefault("SB3_SDQN_TRACEBACK", "1")
    _pool_init()
    with tempfile.TemporaryDirectory(prefix="sb3-sdqn-run-") as tmp:
        folder = Path(tmp)
        write_spec(folder, _relocated(spec, folder))
        ok = _pool_task(str(folder)) and is_done(folder)
        files = {
            p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name not in (SPEC, DONE)  # the driver's spec stays; DONE: the driver's
        }
    return ok, files


def _write_returned(folder: Path, spec: Mapping[str, Any], ok: bool, files: Mapping[str, bytes]) -> None:
    """Write a Ray task's files into the run's ``folder``; a done run's ``meta.json`` and ``DONE`` last."""
    import shutil

    remove_outputs(folder)  # an earlier attempt's files never mix with these
    shutil.rmtree(folder / LOGS, ignore_errors=True)
    root = folder.resolve()
    for name, data in files.items():
        path = (folder / name).resolve()
        if root not in path.parents:
            raise RuntimeError(f"{folder}: a task returned the file {name!r}, outside its run folder")
        if name != META:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
    if ok and META in files:
        meta = json.loads(files[META])
        meta.update(spec)  # the driver's paths, not the node's temporary ones
        mark_done(folder, meta)


class _RayPool:
    """Every run a Ray task (:func:`detached_task`); the driver writes what it returns.

    Joins the Ray instance of this process if there is one (left running at :meth:`close`), else starts
    one: local with ``jobs`` CPUs, or connected to the cluster at ``address``. ``task`` replaces
    :func:`detached_task` (a test's wrapper around it).
    """

    def __init__(
        self,
        jobs: int,
        address: str | None = None,
        task: Callable[[Mapping[str, Any]], tuple[bool, dict[str, bytes]]] = detached_task,
    ) -> None:
        import ray

        self.owned = not ray.is_initialized()
        if self.owned:
            if address is None:
                ray.init(num_cpus=jobs, include_dashboard=False)
            else:
                try:
                    ray.init(address=address)
                except ConnectionError as exc:  # e.g. 'auto' with no cluster on this machine
                    raise ValueError(
                        f"address={address!r} is invalid: no Ray cluster there ({exc}); expected the "
                        "address of a running cluster (`ray start --head`), or 'auto' on one of its nodes"
                    ) from exc
        # max_retries: the task is redone when its worker process dies; retry_exceptions=False: a Python
        # error is the run's own failure (it is caught in the task and reported in worker.log anyway).
        self.remote = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES, retry_exceptions=False)(task)
        self.in_flight: dict[Future, tuple[Any, Path, dict[str, Any]]] = {}

    def submit(self, folder: Path) -> Future:
        spec = read_spec(folder)
        ref = self.remote.remote(spec)
        future = ref.future()
        self.in_flight[future] = (ref, folder, spec)
        return future

    def result(self, future: Future) -> tuple[bool, str]:
        from ray.exceptions import RayError

        _, folder, spec = self.in_flight.pop(future)
        try:
            ok, files = future.result()
        except RayError as exc:  # its worker died RAY_MAX_RETRIES + 1 times, or the task itself failed
            error = f"ray task failed ({type(exc).__name__}; retried only if its worker died): {exc}"
            _write_returned(folder, spec, False, {WORKER_LOG: (error + "\n").encode()})
            return False, error.splitlines()[0]
        _write_returned(folder, spec, ok, files)
        return ok, ""

    def close(self, interrupted: bool) -> None:
        import ray

        if interrupted:  # stop this campaign's tasks
            for ref, _, _ in self.in_flight.values():
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
        self.in_flight.clear()
        if self.owned:
            ray.shutdown()


def _open_backend(backend: str | Backend, jobs: int, address: str | None) -> tuple[Backend, str]:
    """The backend to run on, and its name for the campaign log."""
    if isinstance(backend, str):
        return make_backend(backend, jobs, address), backend
    if address is not None:
        raise ValueError(f"address={address!r} is invalid with a Backend object: expected None")
    return backend, type(backend).__name__


def _report(outcomes: list[Outcome], outcome: Outcome) -> None:
    from tqdm import tqdm

    outcomes.append(outcome)
    if outcome.status != "skipped":  # tqdm.write: printed above the progress bar, not through it
        tqdm.write(f"[{outcome.status:6}] {outcome.run.name} ({outcome.wall_s:.0f} s)", file=sys.stdout)
        if outcome.detail:
            tqdm.write(f"    {outcome.detail}", file=sys.stdout)
        sys.stdout.flush()


def _log_invocation(
    results: Path, started: float, budget: Budget, jobs: int, runs: int, outcomes: list, backend: str
) -> None:
    entry = {
        "started": started,
        "finished": time.time(),
        "wall_s": time.time() - started,
        "budget": budget.name,
        "jobs": jobs,
        "backend": backend,
        "host": socket.gethostname(),
        "cpu_count": os.cpu_count(),
        **{s: sum(o.status == s for o in outcomes) for s in ("done", "skipped", "locked", "failed")},
        "requested": runs,
    }
    append_campaign_log(results, entry)


def run_campaign(
    runs: Sequence[Run],
    budget: Budget,
    results: Path,
    jobs: int = 2,
    force: bool = False,
    keep_checkpoints: bool = False,
    progress: bool = False,
    backend: str | Backend = "local",
    address: str | None = None,
    rerun_stale: bool = False,
) -> list[Outcome]:
    """Do every run not done yet, ``jobs`` at a time; log the call in ``<results>/campaign_log.jsonl``.

    A done run whose recorded scenario differs from the one the code now resolves for it
    (:func:`scenario_changes`, e.g. after a default changed) is stale: refused before anything starts
    (``SystemExit`` naming it and the fields), or with ``rerun_stale`` redone, its folder replaced.

    Runs are claimed one at a time, when a worker is free (a queued run stays free for other
    processes). Workers are long-lived processes (spawned, one torch thread each): a run's imports and
    torch set-up are paid once per worker, not once per run, and every run seeds everything itself, so
    its results do not depend on what the worker ran before, nor on the backend.

    :param backend: ``"local"`` (``jobs`` processes here), ``"ray"`` (Ray tasks; the module docstring),
        or a :class:`Backend` object (closed at the end).
    :param address: the Ray cluster to join (``"auto"``, ``"<host>:<port>"``, ``"ray://..."``); None: a
        local Ray instance of ``jobs`` CPUs. Only with ``backend="ray"``.

    :param progress: show a progress bar on stderr: runs finished of all (those done before this call
        count from the start, so the rate and ETA are this call's), redrawn at least every
        :data:`PROGRESS_REFRESH_S` seconds.
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    from tqdm import tqdm

    if jobs < 1:
        raise ValueError(f"jobs={jobs!r} is invalid: expected an integer ≥ 1")
    if isinstance(backend, str):
        check_backend(backend, address)  # before any file is written
    results = results.resolve()
    finished, stale = _done_runs(runs, budget, results)  # before anything starts
    if stale and not rerun_stale:
        raise SystemExit(_stale_message(stale, results))
    # Inherited by the spawned workers (a Ray task sets them itself): WORKER_ENV, and sb3_sdqn.train's
    # traceback on a failure (in worker.log) instead of a one-line summary.
    os.environ.update(WORKER_ENV)
    os.environ.setdefault("SB3_SDQN_TRACEBACK", "1")
    pool, backend_name = _open_backend(backend, jobs, address)  # before any file: Ray may not be there
    try:
        results.mkdir(parents=True, exist_ok=True)
    except BaseException:
        pool.close(interrupted=False)
        raise
    started, outcomes, pending = time.time(), [], list(runs)
    bar = tqdm(
        total=len(runs),
        initial=len(finished),
        desc="campaign",
        unit="run",
        file=sys.stderr,
        disable=not progress,
    )

    def report(outcome: Outcome) -> None:
        _report(outcomes, outcome)
        if outcome.run.folder(results) not in finished:  # those are in the bar's start already
            bar.update()

    in_flight: dict[Any, tuple[Run, Path, float]] = {}
    try:
        while pending or in_flight:
            while pending and len(in_flight) < jobs:
                run = pending.pop(0)
                try:
                    if run.name in stale:  # its old results go only now, when it is redone
                        shutil.rmtree(run.folder(results))
                    folder = _start(run, budget, results, force, keep_checkpoints)
                except Exception as exc:  # e.g. an invalid config: this run fails, the campaign goes on
                    report(Outcome(run, "failed", 0.0, f"{type(exc).__name__}: {exc}"))
                    continue
                if folder is None:
                    report(Outcome(run, "skipped" if is_done(run.folder(results)) else "locked"))
                else:
                    in_flight[pool.submit(folder)] = (run, folder, time.time())
            if in_flight:
                for future in wait(in_flight, timeout=PROGRESS_REFRESH_S, return_when=FIRST_COMPLETED)[0]:
                    run, folder, t0 = in_flight.pop(future)
                    ok, error = pool.result(future)
                    report(_finish(run, folder, ok, time.time() - t0, error))
                bar.refresh()  # the elapsed time moves on while runs of minutes are in flight
    finally:
        bar.close()
        pool.close(interrupted=bool(in_flight))
        for _, folder, _ in in_flight.values():  # interrupted: free the claimed runs
            release(folder)
        _log_invocation(results, started, budget, jobs, len(runs), outcomes, backend_name)
    return outcomes


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.campaign", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--budget", choices=("paper", "smoke"), default=None, help="paper: 300 episodes (default)"
    )
    parser.add_argument("--episodes", type=int, default=None, help="paper settings with N training episodes")
    parser.add_argument(
        "--eval-every", type=int, default=None, help="episodes between evaluation checkpoints (default: ~30)"
    )
    parser.add_argument(
        "--eval-set",
        choices=("evaluation", "validation"),
        default="evaluation",
        help="episodes to evaluate on: the reported evaluation episodes, or validation ones for tuning",
    )
    parser.add_argument("--seeds", type=int, default=5, help="training seeds per variant (F4: --f4-seeds)")
    parser.add_argument("--f4-seeds", type=int, default=3)
    parser.add_argument("-j", "--jobs", type=int, default=2, help="runs at once (one core each)")
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local: -j worker processes here (default); ray: one Ray task per run (pip install "
        "'sb3-sdqn[cluster]')",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the cluster to join (auto, <host>:<port>, ray://<host>:<port>); "
        "default: a local Ray instance of -j CPUs",
    )
    parser.add_argument("--results", type=Path, default=ROOT / "results")
    parser.add_argument(
        "--only",
        default=None,
        help=f"comma-separated figures, of {','.join(FIGURES)} (<figure>_paper: in the paper regime)",
    )
    parser.add_argument(
        "--variants", default=None, help="comma-separated variants (e.g. sdqn,dqn): only these"
    )
    parser.add_argument(
        "--force", action="store_true", help="break locks held by other hosts or live processes"
    )
    parser.add_argument("--keep-checkpoints", action="store_true", help="keep every checkpoint zip")
    parser.add_argument("--list", action="store_true", help="print the runs and their state, run nothing")
    parser.add_argument(
        "--rerun-stale",
        action="store_true",
        help="redo done runs made with another scenario or other hyperparameters than the code now gives "
        "them (default: refuse)",
    )
    parser.add_argument(
        "--record-scenario",
        action="store_true",
        help="write today's resolved scenario into done runs that recorded none (made before runs "
        "recorded one), run nothing; only while the defaults are those they ran with",
    )
    parser.add_argument(
        "--refresh-commands",
        action="store_true",
        help="give done runs whose scenario is today's the training command that reproduces it today "
        "(after a default changed under a pin), run nothing",
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (runs done, ETA) on stderr"
    )
    parser.add_argument("--worker", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.eval_every is not None and args.eval_every < 1:
        parser.error(f"--eval-every {args.eval_every}: expected an integer ≥ 1")
    try:
        check_backend(args.backend, args.address)
    except ValueError as exc:  # argparse's one-line error, exit code 2, before any work
        parser.error(f"--backend/--address: {exc}")
    if args.budget == "smoke":
        args.seeds, args.f4_seeds = min(args.seeds, 2), min(args.f4_seeds, 2)
    return args


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if args.worker is not None:
        try:
            worker(args.worker)
        except BaseException:
            traceback.print_exc()
            return 1
        return 0
    signal.signal(signal.SIGTERM, _interrupt)  # a scheduler's kill cleans up like Ctrl-C
    budget = budget_for(args.budget, args.episodes, args.eval_set)
    if args.eval_every is not None:
        budget = dataclasses.replace(
            budget, name=f"{budget.name}-every{args.eval_every}", eval_every=args.eval_every
        )
    figures = None if args.only is None else [f.strip() for f in args.only.split(",") if f.strip()]
    variants = None if args.variants is None else [v.strip() for v in args.variants.split(",") if v.strip()]
    runs = select_runs(figures, budget, args.seeds, args.f4_seeds, variants)
    if args.list:
        for run in runs:
            folder = run.folder(args.results)
            state = "done" if is_done(folder) else "locked" if is_locked(folder) else "todo"
            if state == "done" and scenario_changes(run, budget, args.results):
                state = "stale"
            print(f"{state:6} {run.name}")
        return 0
    if args.record_scenario:
        written = record_scenarios(runs, budget, args.results)
        print(f"campaign: recorded the scenario of {written} done run(s) that had none", flush=True)
        return 0
    if args.refresh_commands:
        written = refresh_commands(runs, budget, args.results)
        print(f"campaign: gave {written} done run(s) today's command for their scenario", flush=True)
        return 0
    print(
        f"campaign: {len(runs)} runs, budget {budget.name} ({budget.episodes} episodes, evaluation every "
        f"{budget.eval_every}), -j {args.jobs}, backend {args.backend}, results in {args.results}",
        flush=True,
    )
    outcomes = run_campaign(
        runs,
        budget,
        args.results,
        args.jobs,
        args.force,
        args.keep_checkpoints,
        not args.no_progress,
        args.backend,
        args.address,
        args.rerun_stale,
    )
    counts = {s: sum(o.status == s for o in outcomes) for s in ("done", "skipped", "locked", "failed")}
    print("campaign: " + ", ".join(f"{n} {s}" for s, n in counts.items()), flush=True)
    return 1 if counts["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
