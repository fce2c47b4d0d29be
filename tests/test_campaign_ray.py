"""The campaign on Ray (``--backend ray``): the same results as the local pool, dead workers retried, bad
flags refused.

A module fixture starts a local Ray instance of 2 CPUs (no dashboard) and shuts it down at the end; the
runs are a small subset of the smoke campaign (``test_figures_smoke.py`` runs all of it): one training
run, which exercises everything a run writes, and the F6 simulation. The retry tests wrap the real task
(:func:`experiments.campaign.detached_task`) in functions that kill their own worker process.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import pytest

from experiments import campaign, registry, results
from experiments.registry import SMOKE
from experiments.results import Run, is_done

ray = pytest.importorskip("ray")

SUBSET = ("F1/sdqn", "F6/outage")  # one training run (checkpoints, F2 trajectories), one simulation
TIMING_KEYS = {"host", "started", "finished", "wall_s", "train_wall_s", "eval_wall_s"}


@pytest.fixture(scope="module")
def ray_cluster() -> Iterator[None]:
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        yield
    finally:
        ray.shutdown()


def _runs(keys: tuple[str, ...] = SUBSET) -> list[Run]:
    return [Run(registry.SPECS[key], 0) for key in keys]


def _run_files(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def _meta(folder: Path, root: Path) -> dict[str, Any]:
    """``meta.json`` without its timings and host, the results folder's path replaced by ``<results>``."""
    text = (folder / results.META).read_text().replace(str(root.resolve()), "<results>")
    return {k: v for k, v in json.loads(text).items() if k not in TIMING_KEYS}


def test_no_cluster_at_the_address_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Before the module's Ray instance starts (else it is joined): 'auto' finds no cluster."""
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    if ray.is_initialized() or (Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster").exists():
        pytest.skip("a Ray instance is running here: 'auto' would join it")
    with pytest.raises(ValueError, match=r"address='auto' is invalid: no Ray cluster there"):
        campaign.run_campaign(_runs(), SMOKE, tmp_path / "results", backend="ray", address="auto")
    assert list(tmp_path.iterdir()) == []


def test_ray_backend_gives_the_local_backends_results(ray_cluster: None, tmp_path: Path) -> None:
    """Same runs and seeds on both backends: byte-identical result CSVs and rl-zoo3 config, the same
    files in every run folder, the same meta.json up to timings; a second Ray campaign skips every run."""
    local, remote = tmp_path / "local", tmp_path / "ray"
    runs = _runs()
    for root, backend in ((local, "local"), (remote, "ray")):
        outcomes = campaign.run_campaign(runs, SMOKE, root, jobs=2, backend=backend)
        assert [o.status for o in outcomes] == ["done"] * len(runs), [o.detail for o in outcomes]
    for run in runs:
        a, b = run.folder(local), run.folder(remote)
        files = _run_files(a)
        assert files == _run_files(b) and results.DONE in files and results.LOCK not in files
        same = [f for f in files if f.endswith(".csv") and "/" not in f] + [
            f for f in files if f.endswith("config.yml")
        ]
        assert any(f.startswith("trajectory_ep") for f in same) or run.spec.kind != "train"
        for name in same:
            assert (a / name).read_bytes() == (b / name).read_bytes(), f"{run.name}: {name} differs"
        assert _meta(a, local) == _meta(b, remote)
    log = results.read_campaign_log(remote)
    assert log[-1]["backend"] == "ray" and log[-1]["done"] == len(runs)
    again = campaign.run_campaign(runs, SMOKE, remote, jobs=2, backend="ray")
    assert {o.status for o in again} == {"skipped"}


def _count(path: Path) -> int:
    return len(path.read_text()) if path.exists() else 0


def test_a_worker_that_dies_is_retried_and_its_run_done_once(
    ray_cluster: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first attempt kills its own worker process; Ray retries the task, the driver marks it done once."""
    attempts = tmp_path / "attempts"

    def dies_once(spec: Mapping[str, Any]) -> tuple[bool, dict[str, bytes]]:
        with open(attempts, "a") as file:
            file.write("x")
        if attempts.stat().st_size == 1:  # the first attempt (nothing of this module: the worker lacks it)
            os._exit(1)  # the worker process dies mid-run, as if killed
        return campaign.detached_task(spec)

    marked: list[Path] = []
    mark_done = campaign.mark_done
    monkeypatch.setattr(campaign, "mark_done", lambda f, meta: (marked.append(f), mark_done(f, meta)))
    (run,) = _runs(("F6/outage",))
    pool = campaign._RayPool(1, task=dies_once)
    (outcome,) = campaign.run_campaign([run], SMOKE, tmp_path / "results", jobs=1, backend=pool)
    folder = run.folder(tmp_path / "results")
    assert outcome.status == "done", outcome.detail
    assert _count(attempts) == 2 and marked == [folder]
    assert is_done(folder) and (folder / results.OUTAGE_CSV).is_file()
    assert not (folder / results.FAILED).exists() and not (folder / results.LOCK).exists()


def test_a_worker_that_always_dies_fails_its_run_never_done(
    ray_cluster: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    attempts = tmp_path / "attempts"

    def always_dies(spec: Mapping[str, Any]) -> tuple[bool, dict[str, bytes]]:
        with open(attempts, "a") as file:
            file.write("x")
        os._exit(1)

    monkeypatch.setattr(campaign, "RAY_MAX_RETRIES", 1)  # 2 attempts: a fresh worker process each
    (run,) = _runs(("F6/outage",))
    pool = campaign._RayPool(1, task=always_dies)
    (outcome,) = campaign.run_campaign([run], SMOKE, tmp_path / "results", jobs=1, backend=pool)
    folder = run.folder(tmp_path / "results")
    assert outcome.status == "failed" and "ray task failed" in outcome.detail
    assert _count(attempts) == 2
    assert not is_done(folder) and (folder / results.FAILED).is_file()
    assert not (folder / results.LOCK).exists() and not (folder / results.META).exists()


def test_a_python_error_fails_the_run_without_a_retry(ray_cluster: None, tmp_path: Path) -> None:
    """A training error (caught in the run: FAILED with the traceback in worker.log) and an exception of
    the task itself are the run's failures, each attempted once; the other runs are unaffected."""
    attempts = tmp_path / "attempts"

    def counted(spec: Mapping[str, Any]) -> tuple[bool, dict[str, bytes]]:
        with open(attempts, "a") as file:
            file.write(spec["variant"][0])
        if spec["variant"] == "raises":
            raise RuntimeError("the task itself failed")
        return campaign.detached_task(spec)

    bad = registry.RunSpec("X", "bad", "bad", "train", "sdqn", params={"batch_size": -5})
    raises = registry.RunSpec("X", "raises", "raises", "scripted", "greedy", seeds="one")
    runs = [Run(bad, 0), Run(raises, 0), *_runs(("F6/outage",))]
    pool = campaign._RayPool(2, task=counted)
    outcomes = campaign.run_campaign(runs, SMOKE, tmp_path, jobs=2, backend=pool)
    status = {o.run.spec.variant: o.status for o in outcomes}
    assert status == {"bad": "failed", "raises": "failed", "outage": "done"}
    assert sorted(attempts.read_text()) == ["b", "o", "r"]  # one attempt each
    folder = Run(bad, 0).folder(tmp_path)
    assert (folder / results.FAILED).is_file() and not is_done(folder)
    assert "Traceback" in (folder / results.WORKER_LOG).read_text()
    assert "the task itself failed" in (Run(raises, 0).folder(tmp_path) / results.WORKER_LOG).read_text()


# ---------------------------------------------------------------------- bad flags
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--backend", "dask"], "argument --backend: invalid choice: 'dask' (choose from 'local', 'ray')"),
        (["--address", "auto"], "address='auto' is invalid with backend='local'"),
        (["--backend", "local", "--address", "ray://head:10001"], "expected backend 'ray'"),
        (["--backend", "ray", "--address", " "], "address=' ' is invalid: expected 'auto'"),
    ],
)
def test_bad_backend_flags_fail_before_any_work(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    from experiments.__main__ import main

    out = ["--budget", "smoke", "--results", str(tmp_path / "results")]
    for call in ([*argv, *out, "--docs", str(tmp_path / "docs")], [*argv, *out]):
        entry = main if "--docs" in call else campaign.main  # python -m experiments, -m experiments.campaign
        with pytest.raises(SystemExit) as exit_info:
            entry(call)
        assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_ray_not_installed_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails, find_spec finds nothing
    with pytest.raises(ValueError, match=r"backend='ray' is invalid here: ray is not installed.*\[cluster\]"):
        campaign.run_campaign(_runs(), SMOKE, tmp_path / "results", backend="ray")
    with pytest.raises(SystemExit):
        campaign.parse_args(["--backend", "ray", "--results", str(tmp_path / "results")])
    with pytest.raises(ValueError, match=r"backend='spark' is invalid: expected one of \['local', 'ray'\]"):
        campaign.run_campaign(_runs(), SMOKE, tmp_path / "results", backend="spark")
    assert list(tmp_path.iterdir()) == []
