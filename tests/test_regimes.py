"""The regime axis of the campaign (MODEL.md §13): the paper regime's runs in the registry, their env, their
``spec.json``, and a report that says "not run yet" for runs that have not finished.

The smoke campaign with both regimes end to end is in ``test_figures_smoke.py`` (its module fixture).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from experiments import campaign, launch, registry
from experiments.evaluation import EVAL_SEEDS, make_eval_envs
from experiments.registry import (
    CLAIMS,
    FIGURE_RUNS,
    GENERALIZATION,
    PAPER,
    PAPER_REGIME,
    REGIME_FIGURES,
    SMOKE,
    SPECS,
    figure_id,
    in_regime,
)
from experiments.results import Results, Run

ROOT = Path(__file__).resolve().parents[1]
PAPER_ITEMS = [*(figure_id(f, PAPER_REGIME) for f in REGIME_FIGURES), figure_id("F7", PAPER_REGIME)]
PAPER_KEYS = sorted({k for item in PAPER_ITEMS for k in FIGURE_RUNS[item]})


# ---------------------------------------------------------------------- the registry
@pytest.mark.parametrize("figure", ["T1", "F1", "F3", "F5", "F2"])
def test_every_run_of_a_figure_has_a_paper_regime_twin(figure: str) -> None:
    """F1, F2, F3, F5 and T1 read the same variants in the paper regime, keyed ``<key>@paper``."""
    general = [k for k in FIGURE_RUNS[figure] if SPECS[k].kind != "outage"]
    paper = FIGURE_RUNS[figure_id(figure, PAPER_REGIME)]
    assert paper == tuple(f"{k}@paper" for k in general) == registry.regime_keys(tuple(general), PAPER_REGIME)
    for key, twin in zip(general, paper, strict=True):
        a, b = SPECS[key], SPECS[twin]
        assert (b.regime, a.regime) == (PAPER_REGIME, GENERALIZATION)
        assert (b.algo, b.kind, b.params, b.env_kwargs, b.label) == (
            a.algo,
            a.kind,
            a.params,
            a.env_kwargs,
            a.label,
        )
        assert registry.base_key(twin) == key and registry.regime_of(twin) == PAPER_REGIME


def test_sdqn_plus_has_a_paper_regime_twin_beside_greedy() -> None:
    """F7_paper: SDQN+ (its 90 % goal is judged there) and greedy on the same scenarios, nothing else."""
    assert FIGURE_RUNS[figure_id("F7", PAPER_REGIME)] == (
        f"{registry.SDQN_PLUS}@paper",
        f"{registry.GREEDY}@paper",
    )
    a, b = SPECS[registry.SDQN_PLUS], SPECS[f"{registry.SDQN_PLUS}@paper"]
    assert (b.algo, b.kind, b.params, b.env_kwargs, b.regime) == (
        a.algo,
        a.kind,
        a.params,
        a.env_kwargs,
        PAPER_REGIME,
    )
    assert SPECS[f"{registry.SDQN_PLUS}@paper"].seed_env_kwargs(3) == {
        "scenario_seed": 1003,
        "user_start_radius_m": 150.0,  # the paper's start: 2 users per UAV in the first interval
    }
    assert SPECS[registry.SDQN_PLUS].seed_env_kwargs(3) == registry.GENERALIZATION_REGIME_ENV == {}


def test_each_training_seed_has_its_own_scenario_shared_by_every_variant() -> None:
    """Seed s plays scenario 1000 + s in every paper-regime run (paired by seed); distinct per seed."""
    seeds = range(5)
    by_seed = {s: {SPECS[k].seed_env_kwargs(s)["scenario_seed"] for k in PAPER_KEYS} for s in seeds}
    assert by_seed == {s: {1000 + s} for s in seeds}
    assert len({registry.scenario_seed(s) for s in seeds}) == 5
    assert not set(by_seed[0] | by_seed[4]) & (set(EVAL_SEEDS) | set(seeds) | {7})  # the ladder's map_seed
    with pytest.raises(ValueError, match="seed=-1"):
        registry.scenario_seed(-1)


def test_scripted_references_run_once_per_scenario_in_the_paper_regime() -> None:
    """Greedy and circular are deterministic: one run in the generalization regime, one per seed (its own
    scenario) in the paper regime, so a trained run and its reference are paired by seed."""
    for key in registry.F5_REFERENCES:
        assert SPECS[in_regime(key, PAPER_REGIME)].seeds == "main"
    assert SPECS[registry.GREEDY].seeds == SPECS[registry.CIRCULAR].seeds == "one"
    runs = campaign.select_runs(["F5_paper"], PAPER, 5, 3)
    greedy = [r.seed for r in runs if r.spec.key == in_regime(registry.GREEDY, PAPER_REGIME)]
    sdqn = [r.seed for r in runs if r.spec.key == in_regime(registry.SDQN, PAPER_REGIME)]
    assert greedy == sdqn == [0, 1, 2, 3, 4]


def test_the_generalization_regime_keys_and_runs_are_unchanged() -> None:
    """Nothing already computed moves: the old keys, their folders, no scenario_seed in their env, and the
    default start (users in the paper's pairs; r = 0 was pinned until the regime was redone at r = 150)."""
    assert (registry.SDQN, registry.GREEDY, registry.SDQN_CHANNEL_PAPER) == (
        "F1/sdqn",
        "F5/greedy",
        "T1/sdqn_channel_paper",
    )
    assert FIGURE_RUNS["T1"][-1] == registry.OUTAGE and len(FIGURE_RUNS["F5"]) == 9
    for spec in registry.RUNS:
        if spec.regime == GENERALIZATION:
            assert "@" not in spec.key and "scenario_seed" not in spec.env_kwargs
            assert spec.seed_env_kwargs(3) == spec.seed_env_kwargs(None) == spec.env_kwargs
    assert Run(SPECS[registry.SDQN], 2).folder(Path("results")) == Path("results/F1/sdqn/seed2")
    twin = Run(SPECS[in_regime(registry.SDQN, PAPER_REGIME)], 2)
    assert twin.folder(Path("results")) == Path("results/F1/sdqn@paper/seed2")


def test_a_committed_runs_spec_is_what_the_launcher_writes_today() -> None:
    """A committed generalization-regime run: its scenario and training command are what would be run
    today (the default start, which the command does not name)."""
    folder = ROOT / "results" / "F1" / "sdqn_lr0.01" / "seed0"
    if not (folder / "spec.json").is_file():
        pytest.skip("no committed run of it")
    committed = json.loads((folder / "spec.json").read_text())
    spec = launch.make_spec_json(Run(SPECS[registry.SDQN_LR_HIGH], 0), PAPER, ROOT / "results")
    for name in ("env_kwargs", "turns_per_episode", "params"):
        assert spec[name] == committed[name]
    assert spec["scenario"] == json.loads((folder / "meta.json").read_text())["scenario"]
    assert spec["scenario"]["user_start_radius_m"] == registry.regime_start_m(GENERALIZATION) == 150.0
    assert "user_start_radius_m" not in committed["train_command"]
    assert campaign._argv_here(spec) == campaign._argv_here(committed)  # -f names the machine that ran it


def test_both_regimes_start_users_in_the_paper_pairs() -> None:
    """The generalization regime sets no start of its own: the default, as the paper regime's (MODEL.md
    §13.2); every committed run of it was made so (none stale), and the staging folder is gone."""
    assert registry.regime_start_m(GENERALIZATION) == registry.regime_start_m(PAPER_REGIME) == 150.0
    results = ROOT / "results"
    runs = [Run(SPECS[key], r.seed) for key, done in Results.load(results).runs.items() for r in done]
    general = [run for run in runs if run.spec.regime == GENERALIZATION]
    if not general:
        pytest.skip("no committed run")
    assert [run.name for run in general if campaign.scenario_changes(run, PAPER, results)] == []
    assert not (results / "regen-r150").exists()


def test_paper_regime_spec_carries_the_scenario_in_training_and_evaluation() -> None:
    run = Run(SPECS[in_regime(registry.MUTUAL, PAPER_REGIME)], 3)
    spec = launch.make_spec_json(run, SMOKE, Path("/tmp/results"))
    assert spec["regime"] == PAPER_REGIME
    start = {"user_start_radius_m": 150.0}
    assert spec["env_kwargs"] == {"equal_clusters": True, "duration_s": 10.0, "scenario_seed": 1003, **start}
    assert spec["train"]["env_kwargs"] == {"duration_s": 10.0, "scenario_seed": 1003, **start}
    assert (
        "--env-kwargs duration_s:10.0 scenario_seed:1003 user_start_radius_m:150.0 " in spec["train_command"]
    )
    with pytest.raises(ValueError, match="expected its seed"):
        launch.run_env_kwargs(run.spec, SMOKE)


def test_evaluation_envs_of_a_paper_regime_run_share_its_scenario() -> None:
    """Fresh evaluation envs built with the run's env: one map and destinations; UAV starts differ."""
    env_kwargs = launch.run_env_kwargs(SPECS[in_regime(registry.GREEDY, PAPER_REGIME)], SMOKE, 1)
    envs = make_eval_envs(env_kwargs, 2)
    for env, seed in zip(envs, EVAL_SEEDS, strict=False):
        env.reset(seed=seed)
    a, b = (env.unwrapped.sim for env in envs)
    np.testing.assert_array_equal(a.destinations_xy_m, b.destinations_xy_m)
    np.testing.assert_array_equal(a.street_map.speed_mps, b.street_map.speed_mps)
    assert not np.array_equal(a.uav_xyz_m, b.uav_xyz_m)
    other = make_eval_envs(launch.run_env_kwargs(SPECS[registry.GREEDY], SMOKE), 1)[0]
    other.reset(seed=EVAL_SEEDS[0])
    assert not np.array_equal(other.unwrapped.sim.destinations_xy_m, a.destinations_xy_m)


def test_the_paper_regime_campaign_selects_exactly_its_runs() -> None:
    runs = campaign.select_runs(PAPER_ITEMS, PAPER, 5, 3)
    assert {r.spec.regime for r in runs} == {PAPER_REGIME}
    assert len(runs) == 16 * 5 and sum(r.spec.kind == "train" for r in runs) == 13 * 5  # + SDQN+ (F7_paper)
    every = campaign.select_runs(None, PAPER, 5, 3)  # the full campaign has both regimes
    assert sum(r.spec.regime == PAPER_REGIME for r in every) == len(runs)


def test_claims_in_the_paper_regime_compare_paper_regime_runs() -> None:
    for claim in CLAIMS:
        twin = registry.claim_in_regime(claim, PAPER_REGIME)
        assert (twin.id, twin.kind, twin.metric, twin.sign) == (
            claim.id,
            claim.kind,
            claim.metric,
            claim.sign,
        )
        assert twin.a == (f"{claim.a}@paper" if claim.a else "") and twin.b == (
            f"{claim.b}@paper" if claim.b else ""
        )
        assert all(k in SPECS for k in (twin.a, twin.b) if k)


# ---------------------------------------------------------------------- the report without runs
def test_report_without_any_run_says_not_run_yet(tmp_path: Path) -> None:
    """An empty results folder: every figure and both T1 tables are written, nothing invents a verdict."""
    from experiments.figures import make_figures
    from experiments.report import write_report

    results, docs = tmp_path / "results", tmp_path / "docs"
    results.mkdir()
    infos = make_figures(results, docs)
    text = write_report(results, docs, infos).read_text()
    first = text.split("\n\n")[2]
    assert first.startswith("**Which claims hold in which regime")
    assert "Paper regime: **not run yet** (0 of 80 runs finished)" in first  # F7_paper: SDQN+'s 5
    command = (
        "python -m experiments.campaign --budget paper --only "
        "F1_paper,F2_paper,F3_paper,F5_paper,T1_paper,F7_paper"
    )
    assert f"`{command} --seeds 5 -j 2`" in first
    sdqn_plus = text.split("## What makes SDQN learn")[1].split("\n\n")[1]
    assert "not known yet" in sdqn_plus and "nan" not in sdqn_plus
    f7_paper = "python -m experiments.campaign --budget paper --only F7_paper --seeds 5 -j 2"
    assert f"the goal is ≥ 90 % of greedy: **not run yet** (`{f7_paper}`" in sdqn_plus
    for name in ("T1", "T1_paper"):
        table = (docs / "figures" / f"{name}.csv").read_text()
        assert "holds" not in table and "inconclusive" not in table and table.count("not run yet") >= 12


def test_a_variant_the_figures_do_not_run_is_refused_by_name() -> None:
    """``--only F5_paper --variants circular`` would select nothing: its variant is ``circular@paper``."""
    with pytest.raises(ValueError, match=r"variants \['circular'\] are not run by figures \['F5_paper'\]"):
        campaign.select_runs(["F5_paper"], PAPER, 5, 3, ["circular"])
    (run,) = campaign.select_runs(["F5_paper"], PAPER, 1, 1, ["circular@paper"])
    assert run.spec.key == "F5/circular@paper"
