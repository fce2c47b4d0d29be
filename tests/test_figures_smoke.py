"""The results pipeline (experiments/): the smoke campaign end to end, the statistics and the run bookkeeping.

The module fixture runs ``python -m experiments --budget smoke -j 2`` (what ``make figures-smoke`` runs)
into a temporary folder: every run of every figure at a tiny budget (2 episodes of 10 s, 2 seeds, 2
evaluation episodes), then the figures, T1 and RESULTS.md. The tests check form (files there, PNGs decode,
CSVs parse with finite numbers, T1 complete), not science.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from envs.uav_noma.config import ScenarioConfig
from experiments import campaign, launch, metrics, registry, report, results, stats
from experiments.check import PNG_SIGNATURE, check_outputs
from experiments.evaluation import evaluate
from experiments.metrics import evaluate_claim
from experiments.outage import worst_user_outage
from experiments.registry import CLAIMS, CSV_COLUMNS, PLOTS, SMOKE
from experiments.results import Results, Run, RunData, claim, is_done, mark_done, release

ROOT = Path(__file__).resolve().parents[1]
SMOKE_LIMIT_S = 150  # target ≤ 90 s on 2 idle cores; headroom for a loaded machine


def _env() -> dict[str, str]:
    drop = {"MAKEFLAGS", "MFLAGS", "MAKELEVEL"}
    return {k: v for k, v in os.environ.items() if k not in drop}


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> dict:
    base = tmp_path_factory.mktemp("smoke")
    results, docs = base / "results", base / "docs"
    cmd = [sys.executable, "-m", "experiments", "--budget", "smoke", "-j", "2"]
    cmd += ["--results", str(results), "--docs", str(docs)]
    t0 = time.time()
    proc = subprocess.run(
        cmd, cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=SMOKE_LIMIT_S + 60
    )
    return {"proc": proc, "results": results, "docs": docs, "wall_s": time.time() - t0}


# ---------------------------------------------------------------------- the smoke pipeline
def test_smoke_pipeline_succeeds_in_time(smoke: dict) -> None:
    """Every run finished, the report was written, within the time budget of the test suite."""
    proc = smoke["proc"]
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "0 failed" in proc.stdout
    assert smoke["wall_s"] < SMOKE_LIMIT_S, f"smoke took {smoke['wall_s']:.0f} s"


def test_every_output_is_well_formed(smoke: dict) -> None:
    """experiments.check (the plumbing check of `make figures-smoke`) finds nothing wrong."""
    assert check_outputs(smoke["docs"], strict=True) == []


@pytest.mark.parametrize("name", PLOTS)
def test_figure_png_and_csv(smoke: dict, name: str) -> None:
    figures = smoke["docs"] / "figures"
    png = (figures / f"{name}.png").read_bytes()
    assert png.startswith(PNG_SIGNATURE) and len(png) > 10_000
    table = pd.read_csv(figures / f"{name}.csv")
    assert set(CSV_COLUMNS[name]) <= set(table.columns) and len(table) > 0
    numeric = table[[c for c in CSV_COLUMNS[name] if pd.api.types.is_numeric_dtype(table[c])]]
    assert np.isfinite(numeric.to_numpy(dtype=float)).all()


def test_t1_has_every_claim_with_a_verdict(smoke: dict) -> None:
    table = pd.read_csv(smoke["docs"] / "figures" / "T1.csv")
    assert list(table["id"]) == [c.id for c in CLAIMS]
    assert set(table["verdict"]) <= {"holds", "does not hold", "inconclusive"}
    assert np.isfinite(table[["measured", "ci_low", "ci_high"]].to_numpy(dtype=float)).all()
    assert (table["ci_low"] <= table["measured"] + 1e-12).all() and (
        table["measured"] <= table["ci_high"] + 1e-12
    ).all()


def test_results_md_embeds_figures_t1_and_commands(smoke: dict) -> None:
    text = (smoke["docs"] / "RESULTS.md").read_text()
    for name in PLOTS:
        assert f"](figures/{name}.png)" in text
    assert "| S1 |" in text and "channel='paper'" in text
    assert "python -m sb3_sdqn.train --algo sdqn " in text
    assert "Wall time of the campaign here" in text
    assert "budget 'smoke'" in text  # the report says which budget it got


def test_paper_regime_runs_train_and_evaluate_on_their_seeds_scenario(smoke: dict) -> None:
    """Every paper-regime run of the smoke: scenario_seed = 1000 + seed in the training env (spec and the
    env rl-zoo3 saved) and in the evaluation env; no generalization-regime run has one."""
    from sb3_sdqn.cli_checks import read_run_yaml

    paper = [r for r in campaign.select_runs(None, SMOKE, 2, 2) if r.spec.regime == registry.PAPER_REGIME]
    assert {r.spec.kind for r in paper} == {"train", "scripted"} and len(paper) == 32  # 2 of SDQN+
    for run in paper:
        spec = json.loads((run.folder(smoke["results"]) / results.SPEC).read_text())
        scenario = {"scenario_seed": 1000 + run.seed, "user_start_radius_m": 150.0}
        assert spec["regime"] == registry.PAPER_REGIME
        assert spec["env_kwargs"].items() >= scenario.items()  # what every evaluation env is built with
        if spec["kind"] == "train":
            assert spec["train"]["env_kwargs"].items() >= scenario.items()
            assert f"scenario_seed:{1000 + run.seed} user_start_radius_m:150.0" in spec["train_command"]
            (saved,) = (run.folder(smoke["results"]) / "logs").glob("*/*/UAVNoma-v0/config.yml")
            assert dict(read_run_yaml(saved)["env_kwargs"]).items() >= scenario.items()
    general = json.loads((smoke["results"] / "F5" / "greedy" / "seed0" / results.SPEC).read_text())
    assert "scenario_seed" not in general["env_kwargs"] and general["regime"] == registry.GENERALIZATION


def test_report_renders_both_regimes(smoke: dict) -> None:
    """The first paragraph gives each regime's verdicts; T1, F1, F2, F3 and F5 appear in both regimes."""
    text = (smoke["docs"] / "RESULTS.md").read_text()
    first = text.split("\n\n")[2]
    assert first.startswith("**Which claims hold in which regime")
    paper = first.split("Paper regime: ")[1].split(". Generalization regime: ")[0]
    assert "not run yet" not in paper and "C12" in paper  # every paper-regime run is there
    for part in (
        "### T1 in the paper regime (the primary rows)",
        "### T1 in the generalization regime",
        "### The regimes side by side",
        "](figures/F5_paper.png)",
        "](figures/F2_paper.png)",
    ):
        assert part in text
    table = pd.read_csv(smoke["docs"] / "figures" / "T1_paper.csv")
    assert set(table["a"].dropna()) - {registry.OUTAGE} <= {k for k in registry.SPECS if k.endswith("@paper")}
    regimes = pd.read_csv(smoke["docs"] / "figures" / "regimes.csv")
    assert set(regimes["regime"]) == set(registry.REGIMES) and (regimes["n_seeds"] == 2).sum() >= 16


def test_report_without_the_paper_regime_says_not_run_yet(smoke: dict, tmp_path: Path) -> None:
    """The generalization regime alone: its verdicts stand, the paper regime's are "not run yet" with the
    command that runs them, and nothing crashes."""
    import shutil

    from experiments.figures import make_figures
    from experiments.report import write_report

    copy, docs = tmp_path / "results", tmp_path / "docs"
    shutil.copytree(smoke["results"], copy, ignore=shutil.ignore_patterns("*@paper", "logs"))
    infos = make_figures(copy, docs)
    text = write_report(copy, docs, infos, seeds=2, f4_seeds=2).read_text()
    first = text.split("\n\n")[2]
    assert "Paper regime: **not run yet** (0 of 32 runs finished), so no verdict is given" in first
    assert "`python -m experiments.campaign --budget smoke --only F1_paper,F2_paper" in first
    assert "Generalization regime: **holds**" in first or "Generalization regime: **inconclusive**" in first
    paper = pd.read_csv(docs / "figures" / "T1_paper.csv")
    assert set(paper["verdict"]) <= {"not run yet", "holds", "does not hold"}  # C12 alone has a verdict
    assert (paper["verdict"] == "not run yet").sum() == len(CLAIMS) - 1
    assert "| F1_paper | 0 of 4 | 0 | 5 | **not run yet** |" in text


def test_run_folders_hold_curve_trace_and_marker(smoke: dict) -> None:
    folder = smoke["results"] / "F1" / "sdqn" / "seed0"
    curve = pd.read_csv(folder / "eval_curve.csv")
    assert list(curve.columns[:2]) == ["episode", "mean_throughput_mb"]
    assert list(curve["episode"]) == [1.0, 2.0]  # one checkpoint per episode at the smoke budget
    per_seed = curve.filter(like="seed").to_numpy()
    assert per_seed.shape == (2, SMOKE.n_eval_episodes)
    np.testing.assert_allclose(curve["mean_throughput_mb"], per_seed.mean(axis=1))
    assert len(pd.read_csv(folder / "trace.csv")) == 10  # 10 time steps of 1 s
    assert {p.name for p in folder.glob("trajectory_ep*.csv")} == {"trajectory_ep1.csv", "trajectory_ep2.csv"}
    assert is_done(folder) and not (folder / results.LOCK).exists()
    meta = json.loads((folder / results.META).read_text())
    assert meta["budget"]["name"] == "smoke" and meta["train_wall_s"] > 0


def test_campaign_progress_bar_counts_runs_on_stderr_only(smoke: dict) -> None:
    """`make figures` shows runs finished of all with an ETA on stderr; stdout keeps its lines."""
    n = len(campaign.select_runs(None, SMOKE, 2, 2))
    err, out = smoke["proc"].stderr, smoke["proc"].stdout
    updates = [(int(a), int(b)) for a, b in re.findall(r"campaign: +\d+%\|[^|]*\| (\d+)/(\d+) \[", err)]
    assert updates[0] == (0, n) and updates[-1] == (n, n)
    assert re.search(rf"campaign: 100%\|[^|]*\| {n}/{n} \[[\d:]+<00:00", err)
    assert "campaign: 100%" not in out and f"campaign: {n} runs, budget smoke" in out


def test_rerun_skips_finished_runs(smoke: dict) -> None:
    """A second campaign over the same folder does nothing: every run has its DONE marker."""
    runs = campaign.select_runs(None, SMOKE, 2, 2)
    outcomes = campaign.run_campaign(runs, SMOKE, smoke["results"], jobs=1)
    assert {o.status for o in outcomes} == {"skipped"}
    assert len(outcomes) == len(runs)


def test_progress_bar_starts_at_the_runs_already_done(smoke: dict, capsys: pytest.CaptureFixture) -> None:
    """Finished runs count from the start (the ETA is this call's work), skipping them adds nothing."""
    runs = campaign.select_runs(None, SMOKE, 2, 2)
    campaign.run_campaign(runs, SMOKE, smoke["results"], jobs=1, progress=True)
    captured = capsys.readouterr()
    updates = re.findall(r"campaign: +(\d+)%\|[^|]*\| (\d+)/(\d+) \[", captured.err)
    assert updates and set(updates) == {("100", str(len(runs)), str(len(runs)))}
    assert captured.out == ""  # skipped runs print nothing


def test_other_budget_in_the_same_folder_is_refused(smoke: dict) -> None:
    runs = campaign.select_runs(["F6"], registry.PAPER, 1, 1)
    with pytest.raises(SystemExit, match="budget"):
        campaign.run_campaign(runs, registry.PAPER, smoke["results"], jobs=1)


def _greedy_run_copy(smoke: dict, tmp_path: Path) -> tuple[Run, Path]:
    """F5/greedy/seed0 of the smoke (evaluation only: seconds to redo), copied to a results folder."""
    import shutil

    (run,) = campaign.select_runs(["F5"], SMOKE, 1, 1, ["greedy"])
    copy = tmp_path / "results"
    shutil.copytree(run.folder(smoke["results"]), run.folder(copy))
    return run, copy


def _edit_meta(folder: Path, edit: Callable[[dict], object]) -> None:
    meta = json.loads((folder / results.META).read_text())
    edit(meta)
    results.write_meta(folder, meta)


def test_runs_record_their_resolved_scenario(smoke: dict) -> None:
    """spec.json and meta.json hold every ScenarioConfig field the run resolved, defaults included."""
    (run,) = campaign.select_runs(["F1"], SMOKE, 1, 1, ["sdqn"])
    folder = run.folder(smoke["results"])
    spec, meta = (json.loads((folder / name).read_text()) for name in (results.SPEC, results.META))
    assert set(spec["scenario"]) == set(ScenarioConfig.field_names())
    assert meta["scenario"] == spec["scenario"] == launch.run_scenario(spec["env_kwargs"])
    assert spec["scenario"]["scenario_seed"] == ScenarioConfig().scenario_seed  # a default
    assert spec["scenario"]["user_start_radius_m"] == registry.regime_start_m(registry.GENERALIZATION)
    # and the hyperparameters it trained with: the YAML's, with the smoke budget's overrides on top
    assert meta["hyperparameters"] == spec["hyperparameters"] == launch.run_hyperparameters(run.spec, SMOKE)
    assert spec["hyperparameters"]["learning_starts"] == SMOKE.params["sdqn"]["learning_starts"]
    assert "env_kwargs" not in spec["hyperparameters"] and "n_timesteps" not in spec["hyperparameters"]


def test_a_run_made_with_other_hyperparameters_is_stale(smoke: dict, tmp_path: Path) -> None:
    """A YAML edited since the run (simulated: the recorded values edited) is refused by name; a key
    only one side has counts; a run that recorded none (made before runs recorded them) is not compared."""
    import shutil

    (run,) = campaign.select_runs(["F1"], SMOKE, 1, 1, ["sdqn"])
    copy = tmp_path / "results"
    shutil.copytree(run.folder(smoke["results"]), run.folder(copy), ignore=shutil.ignore_patterns("logs"))
    folder = run.folder(copy)
    now = launch.run_hyperparameters(run.spec, SMOKE)
    _edit_meta(folder, lambda meta: meta["hyperparameters"].update(learning_rate=0.5, old_key=1))
    assert campaign.scenario_changes(run, SMOKE, copy) == {
        "hyperparameter learning_rate": (0.5, now["learning_rate"]),
        "hyperparameter old_key": (1, None),
    }
    with pytest.raises(
        SystemExit, match=rf"F1/sdqn/seed0: hyperparameter learning_rate 0.5 → {now['learning_rate']!r}"
    ):
        campaign.run_campaign([run], SMOKE, copy, jobs=1)
    assert is_done(folder)  # nothing touched
    _edit_meta(folder, lambda meta: meta.pop("hyperparameters"))
    assert campaign.scenario_changes(run, SMOKE, copy) == {}


def test_a_run_made_with_another_default_is_stale(smoke: dict, tmp_path: Path) -> None:
    """A changed default (simulated: the recorded value edited) is refused, listed, then redone on demand."""
    run, copy = _greedy_run_copy(smoke, tmp_path)
    folder = run.folder(copy)
    now = launch.run_scenario(launch.run_env_kwargs(run.spec, SMOKE, run.seed))["user_start_radius_m"]
    _edit_meta(folder, lambda meta: meta["scenario"].update(user_start_radius_m=42.0))
    before = sorted(p.name for p in folder.iterdir())
    with pytest.raises(SystemExit, match=rf"F5/greedy/seed0: user_start_radius_m 42.0 → {now!r}"):
        campaign.run_campaign([run], SMOKE, copy, jobs=1)
    assert sorted(p.name for p in folder.iterdir()) == before and is_done(folder)  # nothing touched
    args = ["--budget", "smoke", "--only", "F5", "--variants", "greedy", "--seeds", "1", "--list"]
    listed = subprocess.run(
        [sys.executable, "-m", "experiments.campaign", *args, "--results", str(copy)],
        cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    assert "stale  F5/greedy/seed0" in listed.stdout
    (outcome,) = campaign.run_campaign([run], SMOKE, copy, jobs=1, rerun_stale=True)
    assert outcome.status == "done" and campaign.scenario_changes(run, SMOKE, copy) == {}
    assert json.loads((folder / results.META).read_text())["scenario"]["user_start_radius_m"] == now


def test_a_run_recorded_before_a_budget_field_existed_counts_as_its_default(
    smoke: dict, tmp_path: Path
) -> None:
    """Runs made before Budget had eval_set are evaluation-set runs: skipped as done, not refused."""
    run, copy = _greedy_run_copy(smoke, tmp_path)
    _edit_meta(run.folder(copy), lambda meta: meta["budget"].pop("eval_set"))
    (outcome,) = campaign.run_campaign([run], SMOKE, copy, jobs=1)
    assert outcome.status == "skipped"


def test_record_scenario_fills_only_runs_that_recorded_none(smoke: dict, tmp_path: Path) -> None:
    run, copy = _greedy_run_copy(smoke, tmp_path)
    folder = run.folder(copy)
    _edit_meta(folder, lambda meta: meta.pop("scenario"))
    assert campaign.scenario_changes(run, SMOKE, copy) == {}  # unrecorded: not stale, but unguarded
    assert campaign.record_scenarios([run], SMOKE, copy) == 1
    meta = json.loads((folder / results.META).read_text())
    assert (
        meta["scenario"] == launch.run_scenario(meta["env_kwargs"])
        and "record-scenario" in meta["scenario_recorded"]
    )
    assert campaign.record_scenarios([run], SMOKE, copy) == 0  # a recorded scenario is never rewritten


def test_refresh_commands_gives_an_old_run_the_command_of_its_scenario(
    smoke: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run made before its regime pinned a start (its spec names none, as the generalization regime's
    runs were when it pinned r = 0) gets the command that trains its scenario today; a stale run is
    refused. The pin here is the default start, so the smoke run's scenario stays what it played."""
    import shutil

    (run,) = campaign.select_runs(["F1"], SMOKE, 1, 1, ["sdqn"])
    copy = tmp_path / "results"
    shutil.copytree(run.folder(smoke["results"]), run.folder(copy), ignore=shutil.ignore_patterns("logs"))
    folder = run.folder(copy)
    old = json.loads((folder / results.SPEC).read_text())
    assert "user_start_radius_m" not in old["train_command"]
    start = {"user_start_radius_m": registry.regime_start_m(registry.GENERALIZATION)}
    monkeypatch.setattr(registry, "GENERALIZATION_REGIME_ENV", start)
    assert campaign.refresh_commands([run], SMOKE, copy) == 1
    refreshed = json.loads((folder / results.SPEC).read_text())
    assert refreshed["env_kwargs"] == {**old["env_kwargs"], **start}
    assert "--env-kwargs duration_s:10.0 user_start_radius_m:150.0 " in refreshed["train_command"]
    assert {k: v for k, v in refreshed.items() if k not in campaign.COMMAND_KEYS} == {
        k: v for k, v in old.items() if k not in campaign.COMMAND_KEYS
    }
    assert campaign.refresh_commands([run], SMOKE, copy) == 0  # today's already
    _edit_meta(folder, lambda meta: meta["scenario"].update(user_start_radius_m=42.0))
    with pytest.raises(SystemExit, match=r"user_start_radius_m 42\.0 → 150\.0"):
        campaign.refresh_commands([run], SMOKE, copy)


# ---------------------------------------------------------------------- statistics
def test_mean_ci_contains_the_mean() -> None:
    # values 1..10: mean 5.5; the bootstrap CI of the mean is roughly 5.5 ± 1.96·3.03/√10 ≈ [3.7, 7.3]
    est = stats.mean_ci(np.arange(1.0, 11.0))
    assert est.value == 5.5 and est.n == 10
    assert 3.0 < est.low < 5.5 < est.high < 8.0


def test_mean_ci_degenerate_and_single_values() -> None:
    constant = stats.mean_ci([4.0, 4.0, 4.0])
    assert (constant.value, constant.low, constant.high) == (4.0, 4.0, 4.0)
    single = stats.mean_ci([2.5])
    assert single.value == 2.5 and math.isnan(single.low) and math.isnan(single.high) and not single.has_ci
    assert stats.format_ci(single).endswith("[CI n/a, n = 1]")
    with pytest.raises(ValueError, match="values"):
        stats.mean_ci([1.0, float("nan")])


def test_ratio_ci() -> None:
    # mean(a) = 12, mean(b) = 10: ratio 12/10 − 1 = +0.2; well-separated groups → CI excludes 0
    est = stats.ratio_ci([11.0, 12.0, 13.0, 12.0], [10.0, 9.5, 10.5, 10.0])
    assert est.value == pytest.approx(0.2)
    assert 0 < est.low < 0.2 < est.high
    assert stats.ratio_ci([12.0], [10.0]).has_ci is False
    with pytest.raises(ValueError, match="mean is 0"):
        stats.ratio_ci([1.0, 2.0], [0.0, 0.0])


@pytest.mark.parametrize(
    ("low", "high", "sign", "verdict"),
    [
        (0.05, 0.30, +1, "holds"),  # wholly above 0, paper says +
        (-0.30, -0.05, +1, "does not hold"),  # wholly below 0, paper says +
        (-0.10, 0.20, +1, "inconclusive"),  # contains 0
        (-0.30, -0.05, -1, "holds"),  # paper says − (e.g. −10 % training time)
        (0.05, 0.30, -1, "does not hold"),
        (float("nan"), float("nan"), +1, "inconclusive"),  # < 2 seeds
    ],
)
def test_verdict_direction(low: float, high: float, sign: int, verdict: str) -> None:
    value = 0.0 if math.isnan(low) else (low + high) / 2
    assert stats.verdict_direction(stats.Estimate(value, low, high, 5), sign) == verdict


def test_verdict_equivalence_and_at_most() -> None:
    assert stats.verdict_equivalence(stats.Estimate(0.0, -0.05, 0.08, 5), 0.10) == "holds"
    assert stats.verdict_equivalence(stats.Estimate(0.3, 0.15, 0.45, 5), 0.10) == "does not hold"
    assert stats.verdict_equivalence(stats.Estimate(0.1, -0.05, 0.25, 5), 0.10) == "inconclusive"
    assert stats.verdict_at_most(stats.Estimate(200, 150, 240, 5), 250) == "holds"
    assert stats.verdict_at_most(stats.Estimate(280, 260, 300, 5), 250) == "does not hold"
    assert stats.verdict_at_most(stats.Estimate(250, 200, 290, 5), 250) == "inconclusive"
    with pytest.raises(ValueError, match="paper_sign"):
        stats.verdict_direction(stats.Estimate(0, -1, 1, 5), 0)


def _fake_runs(root: Path, variant: str, curves: list[list[float]]) -> list[RunData]:
    """Finished runs with given evaluation curves (one point every 10 of 300 episodes)."""
    runs = []
    for seed, curve in enumerate(curves):
        folder = root / "F1" / variant / f"seed{seed}"
        folder.mkdir(parents=True)
        episodes = np.linspace(0, 300, len(curve))
        pd.DataFrame({"episode": episodes, "mean_throughput_mb": curve}).to_csv(
            folder / "eval_curve.csv", index=False
        )
        runs.append(RunData(seed, {"budget": {"episodes": 300}}, folder))
    return runs


def test_convergence_claims_need_a_curve_that_rises(tmp_path: Path) -> None:
    """C11 times the rise to the final level: a flat curve "converges" at once, which is no evidence."""
    c11 = next(c for c in CLAIMS if c.id == "C11")
    rng = np.random.default_rng(0)
    rising = [list(np.minimum(np.arange(31) / 10, 1.0) * 3 + 1 + rng.normal(0, 0.01, 31)) for _ in range(3)]
    flat = [list(2 + rng.normal(0, 0.05, 31)) for _ in range(3)]
    learned = evaluate_claim(c11, Results(tmp_path, {"F1/sdqn": _fake_runs(tmp_path / "a", "sdqn", rising)}))
    assert learned["verdict"] == "holds" and "note" not in learned
    assert learned["measured"] == pytest.approx(100, abs=10)  # trailing mean reaches 90 % at episode 100
    noise = evaluate_claim(c11, Results(tmp_path, {"F1/sdqn": _fake_runs(tmp_path / "b", "sdqn", flat)}))
    assert noise["verdict"] == "inconclusive" and noise["note"] == "no measurable learning"
    assert noise["measured"] < 100  # the number is still reported, with the note beside it
    assert "no measurable learning" in noise["measured_text"]


def test_paired_reading_matches_seeds_and_removes_the_scenarios_spread(tmp_path: Path) -> None:
    """T1's paired column: NOMA 10 % above OMA on every seed, while the seeds' levels differ five-fold.

    Apart, the groups' CIs overlap (inconclusive); paired by seed every resample is +10 % exactly. OMA's
    seed 3 has no NOMA twin and is left out of the pairs (but not of the verdict's groups).
    """
    c7 = next(c for c in CLAIMS if c.id == "C7")
    noma = _fake_runs(tmp_path / "noma", "sdqn", [[1.1] * 31, [3.3] * 31, [5.5] * 31])
    oma = _fake_runs(tmp_path / "oma", "sdqn_oma", [[1.0] * 31, [3.0] * 31, [5.0] * 31, [9.0] * 31])
    row = evaluate_claim(c7, Results(tmp_path, {c7.a: noma, c7.b: oma}))
    assert row["verdict"] == "inconclusive" and (row["n_a"], row["n_b"]) == (3, 4)
    assert row["n_paired"] == 3 and row["paired_a_above"] == 3 and row["paired_reading"] == "holds"
    assert row["paired_measured"] == pytest.approx(0.10)  # 9.9 / 9.0 − 1, seed 3 left out
    assert row["paired_ci_low"] == pytest.approx(0.10) and row["paired_ci_high"] == pytest.approx(0.10)
    assert report.paired_readings([row]) == "C7 (a above b in 3 of 3 pairs) would read holds"
    c10 = next(c for c in CLAIMS if c.id == "C10")  # one group: no pairs, nothing to read
    single = evaluate_claim(c10, Results(tmp_path, {c10.a: noma}))
    assert single["n_paired"] == 0 and single["paired_reading"] == "n/a"
    assert report.paired_readings([single]) == ""


def test_first_interval_sizes_count_each_runs_clusters_at_t0(tmp_path: Path) -> None:
    """Sizes at a trajectory's first time step, sorted, counted over runs; a run without one is skipped."""
    runs = _fake_runs(tmp_path, "sdqn", [[1.0] * 31] * 3)
    for run, serving in zip(runs[:2], ([0, 0, 1, 1, 2, 2], [1, 1, 1, 1, 2, 2]), strict=True):
        rows = [(0.0, "uav", u, 0.0, 0.0, 100.0, u) for u in range(3)]
        rows += [(0.0, "user", k, 0.0, 0.0, 0.0, s) for k, s in enumerate(serving)]
        rows += [(1.0, "user", k, 0.0, 0.0, 0.0, 0) for k in range(6)]  # later steps do not count
        columns = ["t_s", "kind", "index", "x_m", "y_m", "z_m", "serving"]
        pd.DataFrame(rows, columns=columns).to_csv(run.folder / results.trajectory_name(250), index=False)
    counts = metrics.first_interval_sizes(runs)
    assert counts == {(2, 2, 2): 1, (0, 2, 4): 1}
    assert report.sizes_text(counts) == "(2, 2, 2) on 1, (0, 2, 4) on 1 of 2 seeds"
    assert report.sizes_text({}) == "not run yet"


# ---------------------------------------------------------------------- locks, markers, run table
def test_claim_is_exclusive_and_done_runs_are_skipped(tmp_path: Path) -> None:
    folder = tmp_path / "F1" / "sdqn" / "seed0"
    assert claim(folder)
    assert not claim(folder)  # a second claimer (this live process holds the lock) skips it
    release(folder)
    assert claim(folder)
    mark_done(folder, {"budget": SMOKE.as_dict()})
    release(folder)
    assert is_done(folder) and not claim(folder)  # finished: never claimed again


def test_result_csvs_are_the_bytes_csv_writer_wrote(tmp_path: Path) -> None:
    """results.write_csv goes through pandas but writes what csv.writer did, so committed results stay
    as they are: each value as str (an int stays an int among floats), minimal quoting, \r\n."""
    import csv
    import io

    rng = np.random.default_rng(0)
    values = rng.normal(0, 1, 50) * 10.0 ** rng.integers(-20, 20, 50)
    rows = [[0, float(v), np.float64(v), "noma" if i % 2 else "a,b", np.int64(i), round(float(v), 6), True]
            for i, v in enumerate(values)]  # fmt: skip
    rows.append([1.5, 2, 3, 'say "x"', 4, -0.0, False])
    header = ["episode", "mean", "np", "text", "index", "rounded", "flag"]
    expected = io.StringIO(newline="")
    csv.writer(expected).writerows([header, *rows])
    results.write_csv(tmp_path / "t.csv", header, rows)
    assert (tmp_path / "t.csv").read_bytes() == expected.getvalue().encode()
    results.write_csv(tmp_path / "empty.csv", header, [])
    assert (tmp_path / "empty.csv").read_bytes() == (",".join(header) + "\r\n").encode()


def test_stale_and_foreign_locks(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    folder.mkdir()
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    lock = {"host": socket.gethostname(), "pid": int(dead.stdout), "time": 0}
    (folder / results.LOCK).write_text(json.dumps(lock))
    assert claim(folder)  # its process is gone: broken automatically
    release(folder)
    (folder / results.LOCK).write_text(json.dumps({"host": "elsewhere", "pid": 1, "time": 0}))
    assert not claim(folder)  # another machine's lock: left alone...
    assert claim(folder, force=True)  # ...unless forced


def test_train_kwargs_are_dicts_and_keep_the_yaml_env_kwargs(tmp_path: Path) -> None:
    """The worker calls sb3_sdqn.train.run with dicts; the env is the YAML's plus the overrides, merged
    key by key by the function training uses (mutual keeps equal_clusters)."""
    from sb3_sdqn.train import RunConfig, parse_cli

    run = Run(registry.SPECS["F3/mutual"], seed=3)
    kwargs = launch.train_kwargs(run, SMOKE, Path("logs"))
    assert kwargs["env_kwargs"] == {"duration_s": 10.0}  # the generalization regime adds nothing
    assert kwargs["hyperparams"]["learning_starts"] == 20
    assert kwargs["seed"] == 3 and kwargs["n_timesteps"] == 60  # 2 episodes × 10 steps × 3 UAVs
    assert kwargs["extra_args"][:2] == ["--eval-freq", "-1"]
    assert launch.run_env_kwargs(run.spec, SMOKE) == {"equal_clusters": True, "duration_s": 10.0}
    spec = launch.make_spec_json(run, SMOKE, tmp_path)
    assert json.loads(json.dumps(spec))["train"] == spec["train"]  # spec.json holds them as they are
    assert parse_cli(spec["train_argv"]) == parse_cli(RunConfig(**spec["train"]).argv())
    assert spec["train_command"].startswith("python -m sb3_sdqn.train --algo mutual --env UAVNoma-v0")
    assert "--env-kwargs duration_s:10.0 -params learning_starts:20 batch_size:16" in spec["train_command"]
    paper = launch.train_argv(Run(registry.SPECS["F1/sdqn_lr0.01"], 0), registry.PAPER, Path("logs"))
    assert paper[paper.index("--n-timesteps") + 1] == "162000"  # 300 × 180 × 3
    assert paper[paper.index("--save-freq") + 1] == "5400"  # every 10 episodes
    assert paper[paper.index("-params") + 1] == "learning_rate:0.01"


def test_run_table_covers_every_figure() -> None:
    paper = campaign.select_runs(None, registry.PAPER, 5, 3)
    keys = {r.spec.key for r in paper}
    assert all(key in keys for runs in registry.FIGURE_RUNS.values() for key in runs)
    seeds = {r.spec.key: 0 for r in paper}
    for r in paper:
        seeds[r.spec.key] += 1
    assert seeds["F1/sdqn"] == 5 and seeds["F5/greedy"] == 1 and seeds["F4/sdqn_U4K10_v20_p23"] == 3
    assert (
        seeds["F4/greedy_U4K10_v20_p23"] == 1 and "F4/greedy_U3K6_v10_p29" not in seeds
    )  # F5/greedy's point
    smoke_keys = {r.spec.key for r in campaign.select_runs(None, SMOKE, 2, 2)}
    assert all(any(k in smoke_keys for k in runs) for runs in registry.FIGURE_RUNS.values())


# ---------------------------------------------------------------------- F6 simulation
def test_outage_extremes() -> None:
    """A huge P_max never misses QoS; a tiny one always does (one user: its SNR alone decides)."""
    rng = np.random.default_rng(0)
    loud = worst_user_outage(
        rng, ScenarioConfig(max_tx_power_dbm=80.0), (1, 2), (0.5,), n_draws=5, n_fading=20
    )
    quiet = worst_user_outage(
        rng, ScenarioConfig(max_tx_power_dbm=-60.0), (1, 2), (0.5,), n_draws=5, n_fading=20
    )
    assert loud.shape == (1, 2, 5) and np.all(loud == 0.0)
    assert np.all(quiet == 1.0)


# ---------------------------------------------------------------------- evaluation protocol
def test_evaluation_episodes_are_the_same_every_time() -> None:
    """Two evaluations of a deterministic policy give the same episodes (fresh envs, fixed seeds).

    An env reset a second time with the same seed skips the street-map draw and plays another episode;
    the evaluation must not reuse envs.
    """
    first = evaluate("greedy", {"duration_s": 4.0}, n_episodes=2)
    second = evaluate("greedy", {"duration_s": 4.0}, n_episodes=2)
    np.testing.assert_array_equal(first.throughput_mb, second.throughput_mb)
    assert first.sum_rate_kbps.shape == (2, 4)
    np.testing.assert_allclose(first.throughput_mb, first.sum_rate_kbps.sum(axis=1) / 1e3)  # Σ_t R(t)·1 s, Mb
    assert first.throughput_mb[0] != first.throughput_mb[1]  # two different episodes


def test_a_failing_run_is_reported_and_the_campaign_goes_on(tmp_path: Path) -> None:
    """A run whose training fails gets FAILED (not DONE), frees its lock, and the others still run."""
    bad = registry.RunSpec("X", "bad", "bad", "train", "sdqn", params={"batch_size": -5})
    invalid = registry.RunSpec("X", "invalid", "invalid", "train", "sdqn", env_kwargs={"n_uavs": 0})
    good = registry.RunSpec("X", "greedy", "greedy", "scripted", "greedy", seeds="one")
    runs = [Run(bad, 0), Run(invalid, 0), Run(good, 0)]
    outcomes = {o.run.spec.variant: o for o in campaign.run_campaign(runs, SMOKE, tmp_path, jobs=1)}
    assert outcomes["bad"].status == "failed" and outcomes["invalid"].status == "failed"
    assert "n_uavs" in outcomes["invalid"].detail
    assert outcomes["greedy"].status == "done"
    folder = tmp_path / "X" / "bad" / "seed0"
    assert (
        (folder / results.FAILED).is_file() and not is_done(folder) and not (folder / results.LOCK).exists()
    )
    assert "Traceback" in (folder / "worker.log").read_text()


def test_campaign_wall_time_counts_overlapping_invocations_once() -> None:
    from experiments.metrics import busy_seconds

    log = [{"started": 0, "finished": 10}, {"started": 5, "finished": 12}, {"started": 20, "finished": 25}]
    assert busy_seconds(log) == 17  # [0, 12] and [20, 25]
    assert busy_seconds([]) == 0


def test_campaign_log_leaves_out_invocations_that_ran_nothing(tmp_path: Path) -> None:
    from experiments.report import _campaign_log

    entries = [
        {"started": 0, "finished": 9, "done": 2, "failed": 0},
        {"started": 10, "finished": 10.01, "done": 0, "failed": 0},  # every run already finished
        {"started": 20, "finished": 21, "done": 0, "failed": 1},
    ]
    (tmp_path / results.CAMPAIGN_LOG).write_text("".join(json.dumps(e) + "\n" for e in entries))
    assert [e["started"] for e in _campaign_log(Results(tmp_path))] == [0, 20]


def test_report_names_a_runs_log_folder_where_the_run_lies_now(tmp_path: Path) -> None:
    from experiments.report import _train_command

    argv = ["--algo", "sdqn", "-f", "/elsewhere/results/F1/sdqn/seed0/logs", "--seed", "0"]
    inside = registry.ROOT / "results" / "F1" / "sdqn_moved_here" / "seed0"  # no spec.json: meta's command
    expected = "python -m sb3_sdqn.train --algo sdqn -f results/F1/sdqn_moved_here/seed0/logs --seed 0"
    assert _train_command(RunData(0, {"train_argv": argv}, inside)) == expected
    outside = RunData(0, {"train_argv": argv}, tmp_path / "seed0")
    assert f"-f {tmp_path.resolve() / 'seed0' / 'logs'} " in _train_command(outside)


def test_a_moved_runs_command_is_its_spec_json_s_not_the_one_it_was_run_with(tmp_path: Path) -> None:
    """A run moved when a config changed (``-params exploration_fraction:0.5`` became the YAML's value):
    the report prints the command that trains its configuration today, from spec.json."""
    from experiments.report import _train_command

    as_run = ["--algo", "sdqn_plus", "-f", "/old/logs", "--seed", "0", "-params", "exploration_fraction:0.5"]
    today = ["--algo", "sdqn_plus", "-f", "/new/logs", "--seed", "0"]
    folder = tmp_path / "seed0"
    folder.mkdir()
    results.write_spec(folder, {"train_argv": today})
    command = _train_command(RunData(0, {"train_argv": as_run}, folder))
    assert command == f"python -m sb3_sdqn.train --algo sdqn_plus -f {folder.resolve() / 'logs'} --seed 0"


def test_a_deterministic_reference_meets_the_seed_requirement_with_one_run(tmp_path: Path) -> None:
    from experiments.registry import FIGURE_RUNS, SPECS
    from experiments.report import _budget_section

    paper = {"name": "paper", "episodes": 300}

    def runs(key: str, n: int) -> list[RunData]:
        return [RunData(seed, {"budget": paper}, tmp_path) for seed in range(n)]

    five = {k: runs(k, 1 if SPECS[k].seeds == "one" else 5) for k in FIGURE_RUNS["F5"]}
    row = next(line for line in _budget_section(Results(tmp_path, five), {}) if line.startswith("| F5 "))
    assert "meets the requirement" in row and "5 (+ 1 run per deterministic reference)" in row
    four = {**five, "F5/dqn": runs("F5/dqn", 4)}
    row = next(line for line in _budget_section(Results(tmp_path, four), {}) if line.startswith("| F5 "))
    assert "fewer than 5 seeds" in row


def test_f7_s_seed_requirement_is_sdqn_plus_its_removals_and_the_references(tmp_path: Path) -> None:
    """F7's one-seed search steps (v1's ablations) do not fail the requirement; a removal with 4 does."""
    from experiments.registry import FIGURE_RUNS, REQUIRED_RUNS, SPECS
    from experiments.report import _budget_section

    paper = {"name": "paper", "episodes": 300}

    def runs(n: int) -> list[RunData]:
        return [RunData(seed, {"budget": paper}, tmp_path) for seed in range(n)]

    required = set(REQUIRED_RUNS["F7"])
    exploratory = [k for k in FIGURE_RUNS["F7"] if k not in required]
    assert exploratory and "F7/sdqn_plus_minus_user_offsets" in required
    full = {k: runs(1 if SPECS[k].seeds == "one" or k not in required else 5) for k in FIGURE_RUNS["F7"]}
    row = next(line for line in _budget_section(Results(tmp_path, full), {}) if line.startswith("| F7 "))
    assert f"meets the requirement (its required runs; {len(exploratory)} exploratory" in row
    short = {**full, "F7/sdqn_plus_minus_user_offsets": runs(4)}
    row = next(line for line in _budget_section(Results(tmp_path, short), {}) if line.startswith("| F7 "))
    assert "fewer than 5 seeds" in row


def test_a_one_seed_paper_regime_claim_is_not_reported_as_a_difference() -> None:
    from experiments.report import regime_differences

    paper = [  # as evaluate_claim writes them: a one-arm claim has b = "" and n_b = 0
        {"id": "C7", "verdict": "inconclusive", "n_a": 1, "n_b": 1, "b": "F1/sdqn_oma@paper"},  # no interval
        {"id": "C9", "verdict": "inconclusive", "n_a": 2, "n_b": 2, "b": "F3/sdqn_norecluster@paper"},
        {"id": "C10", "verdict": "holds", "n_a": 3, "n_b": 0, "b": ""},  # one arm, 3 seeds: compared
        {"id": "C11", "verdict": "holds", "n_a": 1, "n_b": 0, "b": ""},
    ]
    general = [{"id": c, "verdict": "holds"} for c in ("C7", "C9", "C10", "C11")]
    differ, few = regime_differences(paper, general)
    assert differ == ["C9 (paper regime: inconclusive; generalization: holds)"]
    assert few == ["C7", "C11"]


def test_f4_reading_hand_values() -> None:
    from experiments.metrics import f4_reading

    # (3, 6): 2 Mb at every speed at 23 dBm but 1 Mb at 20 m/s; 3 Mb everywhere at 29 dBm.
    values = {
        (3, 6, v, 23.0): {0: 1.0 if v == 20.0 else 2.0, 1: 1.0 if v == 20.0 else 2.0}
        for v in (2.0, 5.0, 10.0, 20.0)
    }
    values |= {(3, 6, v, 29.0): {0: 3.0, 1: 3.0} for v in (2.0, 5.0, 10.0, 20.0)}
    values[(3, 6, 2.0, 23.0)][2] = 100.0  # seed 2 finished at one speed only: left out of the power means
    text = f4_reading(values)
    # speed: 1 / mean(2, 2, 100) − 1 = −97.1 %; 1 / 1 at 29 dBm → 0; power: 3 / mean(2, 2, 2, 1) − 1 = +71.4 %
    assert "(U, K) = (3, 6): V_max 20 vs 2 m/s at 23 dBm: -97.1 %" in text
    assert "V_max 20 vs 2 m/s at 29 dBm: +0.0 % [+0.0, +0.0]" in text
    assert "P_max 29 vs 23 dBm: +71.4 % [+71.4, +71.4]" in text
    assert "(4, 10)" not in text  # no runs there
    assert f4_reading({}) == ""


def test_speed_test_reads_sdqn_as_a_share_of_greedy(tmp_path: Path) -> None:
    from experiments.registry import f4_key
    from experiments.report import _speed_test

    def greedy(name: str, value: float) -> list[RunData]:
        folder = tmp_path / name
        folder.mkdir()
        row = {"episode": [300.0], "mean_throughput_mb": [value], **{f"seed{s}": [value] for s in range(20)}}
        pd.DataFrame(row).to_csv(folder / "eval_curve.csv", index=False)
        return [RunData(0, {"budget": {"episodes": 300}}, folder)]

    runs = {
        f4_key(3, 6, 2.0, 29.0): _fake_runs(tmp_path / "slow", "sdqn", [[5.0] * 31, [5.2] * 31]),
        f4_key(3, 6, 2.0, 29.0, "greedy"): greedy("g_slow", 20.0),
        f4_key(3, 6, 20.0, 29.0): _fake_runs(tmp_path / "fast", "sdqn", [[1.0] * 31, [1.2] * 31]),
        f4_key(3, 6, 20.0, 29.0, "greedy"): greedy("g_fast", 10.0),
    }
    lines, finding = _speed_test(Results(tmp_path, runs))
    assert "25.5 %" in lines[0] and "11.0 %" in lines[0]  # 5.1 / 20 and 1.1 / 10
    assert finding is not None and "26% at 2 m/s, 11% at 20 m/s" in finding
    assert _speed_test(Results(tmp_path, {})) == ([], None)


# ---------------------------------------------------------------------- SDQN+: validation episodes, ladder
def test_validation_budget_plays_the_validation_episodes_never_the_evaluation_ones() -> None:
    from experiments.evaluation import EVAL_SEEDS, VALIDATION_SEEDS

    assert not set(EVAL_SEEDS) & set(VALIDATION_SEEDS)
    budget = registry.budget_for("paper", None, "validation")
    assert (budget.name, budget.eval_set, budget.episodes) == ("paper-validation", "validation", 300)
    assert campaign._eval_seeds(budget.as_dict()) == VALIDATION_SEEDS
    assert campaign._eval_seeds(registry.PAPER.as_dict()) == EVAL_SEEDS
    first = evaluate("greedy", {"duration_s": 3.0}, n_episodes=1, seeds=VALIDATION_SEEDS)
    second = evaluate("greedy", {"duration_s": 3.0}, n_episodes=1)
    assert first.throughput_mb[0] != second.throughput_mb[0]  # another episode
    with pytest.raises(ValueError, match="eval_set='test'"):
        registry.budget_for("paper", None, "test")


@pytest.mark.parametrize(
    ("config", "algo", "l3"),
    [("sdqn_plus", "sdqn_plus", "F7/sdqn_plus"), ("sdqn_plus_v1", "sdqn_plus_v1", "F7/sdqn_plus_v1")],
)
def test_ladder_rungs_add_one_difficulty_each(config: str, algo: str, l3: str) -> None:
    """L0 γ = 0, mean channel, one map; L1 + fading; L2 + γ > 0; L3 unseen maps (the generalization
    regime), for SDQN+ and v1."""
    rungs = {s.variant: s for s in registry.RUNS if s.figure == "L" and s.kind == "train"}
    l0, l1, l2 = (rungs[f"{config}_L{i}"] for i in range(3))
    assert (l0.params, l0.env_kwargs) == ({"gamma": 0.0}, {"fading": False, "map_seed": 7})
    assert (l1.params, l1.env_kwargs) == ({"gamma": 0.0}, {"map_seed": 7})
    assert (l2.params, l2.env_kwargs) == ({}, {"map_seed": 7})
    assert f"{config}_L3" not in rungs and registry.ladder_key("L3", config) == l3  # L3: the F7 run
    assert l3 in registry.FIGURE_RUNS["L"] and all(s.algo == algo for s in (l0, l1, l2))
    with pytest.raises(ValueError, match="config='v2'"):
        registry.ladder_key("L0", "v2")


def test_ladder_verdict_says_when_a_harder_rung_passes_an_easier_failing_one() -> None:
    """A failing L0 does not imply failing L3: the verdict names the later rungs that pass."""
    from experiments.report import _ladder_verdict

    def row(rung: str, share: float, seeds: int = 1) -> dict:
        return {"rung": rung, "share_of_greedy": share, "n_seeds": seeds}

    assert _ladder_verdict("SDQN+", [row("L0", 0.4), row("L1", 0.5), row("L3", 0.9)]) == (
        "SDQN+: the lowest rung below 80 % of greedy is **L0**, yet L3 passes: the harder rungs are not "
        "solved through the easier ones."
    )
    assert _ladder_verdict("v1", [row("L0", 0.3), row("L3", 0.3)]).endswith("is **L0**.")
    assert _ladder_verdict("v1", [row("L0", 0.0, seeds=0)]) == "v1: not run yet."
    assert _ladder_verdict("x", [row("L0", 0.9), row("L3", 0.85)]).endswith("(L0, L3) at ≥ 80 % of greedy.")
    assert _ladder_verdict("x", [row("L0", 0, seeds=0), row("L3", 0.85)]).endswith("; not run yet: L0.")


def _done_run(
    root: Path, key: str, seed: int, budget: dict, curve: list[float], scenario: dict | None = None
) -> None:
    """A finished run on disk: its evaluation curve (2 episodes per point, one per evaluation episode)."""
    figure, variant = key.split("/")
    folder = root / figure / variant / f"seed{seed}"
    folder.mkdir(parents=True)
    episodes = np.linspace(0, budget["episodes"], len(curve))
    table = {"episode": episodes, "mean_throughput_mb": curve}
    table |= {f"seed{10000 + i}": curve for i in range(2)}
    pd.DataFrame(table).to_csv(folder / "eval_curve.csv", index=False)
    meta = {"figure": figure, "variant": variant, "seed": seed, "budget": budget}
    mark_done(folder, meta | ({} if scenario is None else {"scenario": scenario}))


def test_longer_budgets_sit_inside_the_results_folder_and_share_its_greedy(tmp_path: Path) -> None:
    """``--results results/episodes400``: its SDQN+ is a row of F7's budget table, never a run of results/."""
    from experiments.metrics import budget_table

    paper = {"name": "paper", "episodes": 300, "eval_set": "evaluation", "n_eval_episodes": 2}
    longer = {**paper, "name": "episodes400", "episodes": 400}
    _done_run(tmp_path, registry.GREEDY, 0, paper, [10.0])
    for seed, final in enumerate((6.0, 8.0)):
        _done_run(tmp_path, registry.SDQN_PLUS, seed, paper, [1.0, 4.0, final])
        _done_run(tmp_path / "episodes400", registry.SDQN_PLUS, seed, longer, [1.0, 4.0, final + 2])
    _done_run(tmp_path / "misnamed", registry.SDQN_PLUS, 0, longer, [1.0, 9.0, 9.0])  # not its budget
    validation = {**longer, "name": "episodes500", "episodes": 500, "eval_set": "validation"}
    _done_run(tmp_path / "episodes500", registry.SDQN_PLUS, 0, validation, [1.0, 9.0, 9.0])

    found = Results.load(tmp_path)
    assert len(found.get(registry.SDQN_PLUS)) == 2
    assert sorted(found.other_budgets()) == ["episodes400", "episodes500"]
    table = budget_table(found)  # episodes500 plays other episodes than greedy: left out
    assert table["budget"].tolist() == ["paper", "episodes400"]
    assert table["final_mb"].tolist() == pytest.approx([7.0, 9.0])
    assert table["share_of_greedy"].tolist() == pytest.approx([0.7, 0.9])
    assert table["n_seeds"].tolist() == [2, 2]


def test_budget_table_pairs_each_longer_configuration_with_its_own_paper_runs(tmp_path: Path) -> None:
    """A candidate trained for longer is a row beside its own 300-episode runs, after SDQN+'s rows; a
    configuration without a longer run is no row."""
    from experiments.metrics import budget_table

    paper = {"name": "paper", "episodes": 300, "eval_set": "evaluation", "n_eval_episodes": 2}
    longer = {**paper, "name": "episodes400", "episodes": 400}
    candidate = registry.sdqn_plus_key("no_action_gap")
    _done_run(tmp_path, registry.GREEDY, 0, paper, [10.0])
    _done_run(tmp_path, registry.SDQN_PLUS, 0, paper, [1.0, 4.0, 8.0])  # no longer run: no row
    _done_run(tmp_path, candidate, 0, paper, [1.0, 4.0, 5.0])
    _done_run(tmp_path / "episodes400", candidate, 0, longer, [1.0, 4.0, 6.0])

    table = budget_table(Results.load(tmp_path))
    assert table["variant"].tolist() == [candidate, candidate]
    assert table["budget"].tolist() == ["paper", "episodes400"]
    assert table["final_mb"].tolist() == pytest.approx([5.0, 6.0])


def test_budget_table_leaves_out_longer_runs_of_another_scenario(tmp_path: Path) -> None:
    """A 400-episode run made before the default start changed (users on the CCC) is no row beside 300-episode
    runs made in the paper's pairs; with the same start it is."""
    from experiments.metrics import budget_table

    paper = {"name": "paper", "episodes": 300, "eval_set": "evaluation", "n_eval_episodes": 2}
    longer = {**paper, "name": "episodes400", "episodes": 400}
    pairs, ccc = {"user_start_radius_m": 150.0}, {"user_start_radius_m": 0.0}
    _done_run(tmp_path, registry.GREEDY, 0, paper, [10.0], pairs)
    _done_run(tmp_path, registry.SDQN_PLUS, 0, paper, [1.0, 4.0, 8.0], pairs)
    _done_run(tmp_path / "episodes400", registry.SDQN_PLUS, 0, longer, [1.0, 4.0, 9.0], ccc)
    assert budget_table(Results.load(tmp_path))["budget"].tolist() == ["paper"]

    _done_run(tmp_path / "episodes400", registry.SDQN_PLUS, 1, longer, [1.0, 4.0, 9.0], pairs)
    table = budget_table(Results.load(tmp_path))  # seed 0 (CCC) and seed 1 (pairs): not one scenario
    assert table["budget"].tolist() == ["paper"]
    shutil.rmtree(tmp_path / "episodes400" / registry.SDQN_PLUS / "seed0")
    table = budget_table(Results.load(tmp_path))
    assert table["budget"].tolist() == ["paper", "episodes400"]
    assert table["final_mb"].tolist() == pytest.approx([8.0, 9.0])


def test_removal_table_pairs_each_removal_with_sdqn_plus_on_the_same_seeds(tmp_path: Path) -> None:
    """A removal's change is the mean of its per-seed differences to SDQN+ on the seeds both have; a seed
    SDQN+ lacks is left out of it, and a removal with no run is a row without a change."""
    from experiments.metrics import removal_table
    from experiments.report import _removal_lines

    paper = {"name": "paper", "episodes": 300, "eval_set": "evaluation", "n_eval_episodes": 2}
    removal = registry.sdqn_plus_key("minus_branching")
    _done_run(tmp_path, registry.GREEDY, 0, paper, [10.0])
    for seed, final in enumerate((8.0, 6.0)):
        _done_run(tmp_path, registry.SDQN_PLUS, seed, paper, [1.0, 4.0, final])
    for seed, final in enumerate((5.0, 5.0, 9.0)):  # seed 2 has no SDQN+ run to pair with
        _done_run(tmp_path, removal, seed, paper, [1.0, 4.0, final])

    table = removal_table(Results.load(tmp_path)).set_index("variant")
    assert table.index.tolist() == [registry.SDQN_PLUS, *registry.F7_REMOVALS]
    assert table.loc[removal, "n_seeds"] == 3 and table.loc[removal, "paired_seeds"] == 2
    assert table.loc[removal, "delta_mb"] == pytest.approx(((5 - 8) + (5 - 6)) / 2)
    assert (
        table.loc[removal, "delta_ci_low"] <= -3.0 + 1e-9 and table.loc[removal, "delta_ci_high"] >= -1 - 1e-9
    )
    assert table.loc[registry.SDQN_PLUS, "paired_seeds"] == 0
    assert (table.loc[registry.SDQN_PLUS, "seed_min_mb"], table.loc[registry.SDQN_PLUS, "seed_max_mb"]) == (
        6,
        8,
    )
    unrun = registry.sdqn_plus_key("minus_dueling")
    assert table.loc[unrun, "n_seeds"] == 0 and np.isnan(table.loc[unrun, "delta_mb"])
    lines = _removal_lines(table.reset_index().to_dict("records"), seeds=5)
    assert any("| -2.00 [" in line for line in lines)  # a change and its CI: 2 paired seeds
    assert any("SDQN+'s own seeds span 6.00–8.00 Mb" in line for line in lines)


def test_share_of_greedy_resamples_seeds_not_greedys_fixed_evaluation_episodes(tmp_path: Path) -> None:
    """Greedy plays the same fixed evaluation episodes as every run: its spread over them is no sampling
    noise, so a greedy of 5 and 15 Mb on two episodes gives the interval of a greedy at 10 Mb on both."""
    from experiments.metrics import share_row

    paper = {"name": "paper", "episodes": 300, "eval_set": "evaluation", "n_eval_episodes": 2}
    for seed, final in enumerate((6.0, 8.0, 7.0)):
        _done_run(tmp_path / "flat", registry.SDQN_PLUS, seed, paper, [1.0, final])
        _done_run(tmp_path / "spread", registry.SDQN_PLUS, seed, paper, [1.0, final])
    _done_run(tmp_path / "flat", registry.GREEDY, 0, paper, [10.0])
    spread = tmp_path / "spread" / "F5" / "greedy" / "seed0"
    spread.mkdir(parents=True)
    table = {"episode": [300.0], "mean_throughput_mb": [10.0], "seed10000": [5.0], "seed10001": [15.0]}
    pd.DataFrame(table).to_csv(spread / "eval_curve.csv", index=False)
    mark_done(spread, {"figure": "F5", "variant": "greedy", "seed": 0, "budget": paper})

    rows = []
    for folder in ("flat", "spread"):
        found = Results.load(tmp_path / folder)
        rows.append(share_row(registry.SDQN_PLUS, found.get(registry.SDQN_PLUS), found.get(registry.GREEDY)))
    flat, spread_row = rows
    assert flat["share_of_greedy"] == pytest.approx(0.7)
    assert 0.6 - 1e-9 <= flat["share_ci_low"] < 0.7 < flat["share_ci_high"] <= 0.8 + 1e-9  # 6, 7, 8 over 10
    for key in ("share_of_greedy", "share_ci_low", "share_ci_high"):
        assert spread_row[key] == pytest.approx(flat[key])


def test_goal_sentence_counts_only_sdqn_plus_at_a_longer_budget() -> None:
    """A candidate above the goal at a longer budget is not SDQN+ reaching it; SDQN+ with every seed is."""
    from experiments.report import _goal_sentence

    def row(variant: str, budget: str, share: float, seeds: int = 5) -> dict:
        episodes = 300 if budget == "paper" else int(budget.removeprefix("episodes"))
        return {
            "variant": variant, "budget": budget, "episodes": episodes, "n_seeds": seeds,
            "final_mb": 10 * share, "final_ci_low": 9 * share, "final_ci_high": 11 * share,
            "share_of_greedy": share, "share_ci_low": share - 0.1, "share_ci_high": share + 0.1,
        }  # fmt: skip

    plus = row(registry.SDQN_PLUS, "paper", 0.7)
    candidate = row(registry.sdqn_plus_key("no_action_gap"), "episodes400", 0.95)
    assert _goal_sentence(plus, [plus, candidate], 5).endswith("70.00 % of greedy's throughput).")
    longer = row(registry.SDQN_PLUS, "episodes400", 0.85)
    assert "reached with 400 training episodes" in _goal_sentence(plus, [plus, candidate, longer], 5)
    assert "nor at a longer budget" in _goal_sentence(plus, [plus, {**longer, "n_seeds": 3}], 5)


@pytest.mark.parametrize(
    ("share", "n_seeds", "verdict"),
    [
        (1.05, 3, "**not established**: 3 of the 5 seeds the goal asks for."),
        (1.05, 5, "so the goal is reached there."),
        (0.85, 5, "**so the goal is not reached there**."),
    ],
)  # fmt: skip
def test_the_paper_regime_goal_needs_every_seed_for_a_verdict(
    share: float, n_seeds: int, verdict: str
) -> None:
    """Three seeds above 90 % of greedy are neither a pass nor a fail; five give the verdict."""
    from experiments.report import _paper_regime_goal
    from experiments.results import FigureInfo

    row = {
        "variant": registry.SDQN_PLUS, "regime": registry.PAPER_REGIME, "n_seeds": n_seeds,
        "share_of_greedy": share, "share_of_greedy_ci_low": share - 0.1,
        "share_of_greedy_ci_high": share + 0.1,
    }  # fmt: skip
    infos = {"regimes": FigureInfo("regimes", "", "", "", "", {}, {"rows": [row]})}
    text = _paper_regime_goal(infos, None, 5)
    assert f"SDQN+ reaches {100 * share:.1f} %" in text and text.endswith(verdict)
