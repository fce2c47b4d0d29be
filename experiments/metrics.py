"""The numbers measured on a campaign's results: per-seed metrics, the tables behind the figures, T1.

Per-seed numbers (the bootstrap's unit, :mod:`experiments.stats`):

- *evaluation throughput* at a checkpoint: the mean over the fixed evaluation episodes;
- *final throughput*: the mean of the evaluation points after 5/6 of the budget (episodes 260–300 of 300:
  ε = 0 from episode 250 on, so these are the converged policy); a scripted policy's single evaluation;
- *episodes to converge*: the first evaluation point whose trailing mean over 3 points reaches 90 % of
  the run's final throughput;
- *first-interval sum rate*: the final model's mean R(t) over t < T_r = 60 s (F3 traces).

Every ratio is :func:`experiments.stats.ratio_of_means` (groups resampled apart by
:func:`experiments.stats.ratio_ci`, or paired by seed by :func:`paired_ratio`), every line fit is
:func:`slope`. The figures (:mod:`experiments.figures`) plot these numbers and the report
(:mod:`experiments.report`) writes them out; neither computes a statistic of its own. Nothing here
trains, plots or writes a file.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from experiments import stats
from experiments.registry import (
    DEFAULT_SCENARIO,
    F4_POLICIES,
    F4_POWERS_DBM,
    F4_SCENARIOS,
    F4_SPEEDS_MPS,
    F5_LEARNED,
    F5_REFERENCES,
    F7_ABLATIONS,
    F7_LEARNED,
    F7_REMOVALS,
    FINAL_FRACTION,
    GREEDY,
    LADDER_CONFIGS,
    LADDER_GREEDY,
    OUTAGE,
    PAPER,
    REGIMES,
    SDQN,
    SDQN_PLUS,
    SPECS,
    Claim,
    f4_key,
    in_regime,
    ladder_key,
)
from experiments.results import OUTAGE_CSV, TRACE_CSV, Results, RunData

CONVERGENCE_LEVEL = 0.9
CONVERGENCE_WINDOW = 3
EQUIVALENCE_MARGIN = 0.10
"""|relative change| below which "no learning" counts as no change (claim C10)."""
RECLUSTER_S = 60.0
NOT_RUN = "not run yet"
"""A claim's status (in place of a verdict) while the runs it compares have not finished."""


# ---------------------------------------------------------------------- per-seed numbers
def final_throughput(run: RunData) -> float:
    """Mean evaluation throughput over the points after 5/6 of the budget (the only point if scripted)."""
    curve = run.curve
    late = curve[curve["episode"] > FINAL_FRACTION * run.episodes + 1e-9]
    rows = late if len(late) else curve.tail(1)
    return float(rows["mean_throughput_mb"].mean())


def convergence_episode(run: RunData) -> float:
    """First evaluation episode whose trailing 3-point mean reaches 90 % of the final throughput."""
    curve = run.curve
    trailing = curve["mean_throughput_mb"].rolling(CONVERGENCE_WINDOW, min_periods=1).mean()
    reached = curve["episode"][trailing >= CONVERGENCE_LEVEL * final_throughput(run)]
    return float(reached.iloc[0]) if len(reached) else float(curve["episode"].iloc[-1])


def first_interval_rate(run: RunData) -> float:
    """The final model's mean sum rate R(t) over t < 60 s, all evaluation episodes (kb/s)."""
    trace = run.table(TRACE_CSV)
    if trace is None:
        raise ValueError(f"{run.folder}: no trace.csv")
    early = trace[trace["t_s"] < RECLUSTER_S].drop(columns="t_s")
    return float(early.to_numpy().mean())


def first_interval_sizes(runs: Sequence[RunData]) -> dict[tuple[int, ...], int]:
    """Cluster sizes at t = 0 (ascending) of each run's F2 trajectory file, and on how many runs.

    The first clustering depends on the users' and UAVs' starts only, not on the model, so any of a
    run's trajectory files (its first evaluation episode) gives it; a run without one is left out.
    """
    counts: dict[tuple[int, ...], int] = {}
    for run in runs:
        files = run.trajectories()
        if not files:
            continue
        table = pd.read_csv(files[0][1])
        start = table[(table["t_s"] == table["t_s"].min()) & (table["kind"] == "user")]
        n_uavs = table.loc[table["kind"] == "uav", "index"].nunique()
        sizes = tuple(sorted(np.bincount(start["serving"].to_numpy(dtype=int), minlength=n_uavs).tolist()))
        counts[sizes] = counts.get(sizes, 0) + 1
    return counts


def first_throughput(run: RunData) -> float:
    """Evaluation throughput at the first evaluation point (before learning starts)."""
    return float(run.curve["mean_throughput_mb"].iloc[0])


def throughput_at(run: RunData, episode: float) -> float:
    """Evaluation throughput at the evaluation point nearest to ``episode``."""
    curve = run.curve
    row = (curve["episode"] - episode).abs().idxmin()
    return float(curve.loc[row, "mean_throughput_mb"])


def slope(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> np.ndarray:
    """Least-squares slope of ``y`` over ``x`` along ``y``'s last axis (one slope per leading index).

    The one line fit of the results: a learning curve's late slope, and F6's outage trend inside a
    bootstrap (vectorized over the resamples). Closed form Σ y·(x − x̄) / Σ (x − x̄)², not ``np.polyfit``:
    it broadcasts over any leading axes, and it is the form F6's published numbers were computed with
    (``np.polyfit`` differs in the last bits, which ``figures.json`` shows).
    """
    centred = np.asarray(x, dtype=float)
    centred = centred - centred.mean()
    return (np.asarray(y, dtype=float) * centred).sum(axis=-1) / (centred**2).sum()


def late_slope(run: RunData) -> float:
    """OLS slope of the evaluation curve over the last third of training, Mb per 100 episodes."""
    curve = run.curve
    late = curve[curve["episode"] >= curve["episode"].max() * 2 / 3]
    if len(late) < 2:
        return 0.0
    return float(slope(late["episode"], late["mean_throughput_mb"]) * 100)


def per_seed(runs: Sequence[RunData], metric: Callable[[RunData], float]) -> np.ndarray:
    return np.array([metric(r) for r in runs], dtype=float)


def paired_ratio(a: np.ndarray, b: np.ndarray) -> stats.Estimate:
    """``mean(a)/mean(b) − 1`` of two numbers per seed, resampled together (paired by seed)."""
    return stats.statistic_ci((a, b), stats.ratio_of_means, paired=True)


def learning_gain(runs: Sequence[RunData]) -> stats.Estimate:
    """Final throughput vs the first evaluation point (the untrained network), paired by seed."""
    return paired_ratio(per_seed(runs, final_throughput), per_seed(runs, first_throughput))


def learned(runs: Sequence[RunData]) -> bool:
    """Whether the learning gain's 95 % CI lies above 0 (needs ≥ 2 seeds)."""
    gain = learning_gain(runs)
    return gain.has_ci and gain.low > 0


def paired_by_seed(
    a: Sequence[RunData], b: Sequence[RunData], metric: Callable[[RunData], float]
) -> tuple[stats.Estimate, int] | None:
    """``mean(a)/mean(b) − 1`` over the seeds both groups ran, each seed's pair resampled together, and
    in how many of those pairs a is above b.

    Why beside the independent ratio: in the paper regime seed s of every variant trains and is
    evaluated on one scenario (``scenario_seed = 1000 + s``), so a seed's two numbers share the
    scenario's difficulty, which pairing removes from the spread. Why the count: with 5 pairs a
    percentile interval is narrow, and the count shows a pair against the rest. ``None`` without a
    common seed.
    """
    by_seed = {r.seed: metric(r) for r in b}
    pairs = [(metric(r), by_seed[r.seed]) for r in a if r.seed in by_seed]
    if not pairs:
        return None
    x, y = np.array(pairs, dtype=float).T
    return paired_ratio(x, y), int((x > y).sum())


def final_estimate(runs: Sequence[RunData]) -> stats.Estimate:
    """Final throughput (Mb): mean and CI over seeds."""
    return stats.mean_ci(per_seed(runs, final_throughput))


def final_ratio(a: Sequence[RunData], b: Sequence[RunData]) -> stats.Estimate:
    """Final throughput of ``a`` vs ``b``: ratio of means, the two groups of seeds resampled apart."""
    return stats.ratio_ci(per_seed(a, final_throughput), per_seed(b, final_throughput))


def eval_episode_values(run: RunData) -> np.ndarray:
    """Per-evaluation-episode throughputs of a run's (single) evaluation point."""
    curve = run.curve
    return curve.filter(like="seed").iloc[-1].to_numpy(dtype=float)


def seed_samples(runs: Sequence[RunData]) -> tuple[dict[int, float], str]:
    """Final throughput (Mb) by seed, and what the samples are."""
    return {r.seed: final_throughput(r) for r in runs}, "seeds"


def reference_samples(runs: Sequence[RunData]) -> tuple[dict[int, float], str]:
    """A scripted policy's final throughputs (Mb): by seed if it has several, else by evaluation episode
    (one run of a deterministic policy)."""
    if len(runs) >= 2:
        return seed_samples(runs)
    return dict(enumerate(eval_episode_values(runs[0]).tolist())), "evaluation episodes"


def reference_estimate(runs: Sequence[RunData]) -> tuple[stats.Estimate, str]:
    """A scripted policy's throughput: CI over seeds if it has several, else over the evaluation episodes."""
    samples, over = reference_samples(runs)
    return stats.mean_ci(list(samples.values())), over


def comparison_samples(runs: Sequence[RunData], scripted: bool) -> np.ndarray:
    """Per-seed final throughputs of a scheme compared with SDQN's; a deterministic reference (one run)
    counts as a constant (twice: no seed spread), so the ratio's CI comes from the other group alone."""
    if scripted and len(runs) < 2:
        return np.repeat(reference_estimate(runs)[0].value, 2)
    return per_seed(runs, final_throughput)


def share_of_gap(value: float, baseline: float, target: float) -> float:
    """How much of the gap from ``baseline`` to ``target`` ``value`` closes (1: all of it)."""
    return (value - baseline) / (target - baseline)


# ---------------------------------------------------------------------- the tables behind the figures
def curve_stats(runs: Sequence[RunData]) -> pd.DataFrame:
    """Mean and 95 % CI over seeds at every evaluation episode that all runs have."""
    if not runs:
        return pd.DataFrame(columns=["episode", "n_seeds", "mean", "ci_low", "ci_high"])
    table = pd.concat(
        [r.curve.set_index("episode")["mean_throughput_mb"].rename(r.seed) for r in runs], axis=1
    )
    table = table.dropna()
    rows = []
    for episode, values in table.iterrows():
        est = stats.mean_ci(values.to_numpy())
        rows.append([float(episode), est.n, est.value, est.low, est.high])
    return pd.DataFrame(rows, columns=["episode", "n_seeds", "mean", "ci_low", "ci_high"])


def trace_stats(runs: Sequence[RunData]) -> pd.DataFrame:
    """Sum rate per time step: per seed the mean over evaluation episodes, then mean and CI over seeds."""
    traces = [t for r in runs if (t := r.table(TRACE_CSV)) is not None]
    if not traces:
        return pd.DataFrame(columns=["t_s", "n_seeds", "mean", "ci_low", "ci_high"])
    per_seed_rate = np.stack([t.drop(columns="t_s").to_numpy().mean(axis=1) for t in traces])  # [seeds, T]
    rows = []
    for i, t in enumerate(traces[0]["t_s"]):
        est = stats.mean_ci(per_seed_rate[:, i])
        rows.append([float(t), est.n, est.value, est.low, est.high])
    return pd.DataFrame(rows, columns=["t_s", "n_seeds", "mean", "ci_low", "ci_high"])


def f4_power_means(by_sample: Mapping[float, Mapping[int, float]]) -> np.ndarray:
    """Per sample, the mean over speeds; only samples present at every speed (else the means mix speeds)."""
    common = set.intersection(*(set(v) for v in by_sample.values())) if by_sample else set()
    return np.array([np.mean([v[s] for v in by_sample.values()]) for s in sorted(common)], dtype=float)


F4Point = tuple[int, int, float, float]
"""(U, K, V_max in m/s, P_max in dBm)."""


def f4_reading(values: Mapping[F4Point, Mapping[int, float]]) -> str:
    """What one policy's F4 curves show, in numbers: the change from the slowest to the fastest users per
    P_max, and the higher vs the lower P_max (per sample, averaged over the speeds), per (U, K); ratios of
    means with 95 % CIs.

    :param values: per point, the final throughput (Mb) of each sample (a seed, or an evaluation episode
        for a deterministic reference).
    """
    slow, fast = min(F4_SPEEDS_MPS), max(F4_SPEEDS_MPS)
    low_p, high_p = min(F4_POWERS_DBM), max(F4_POWERS_DBM)
    parts = []
    for n_uavs, n_users in F4_SCENARIOS:

        def at(speed: float, power: float, u: int = n_uavs, k: int = n_users) -> Mapping[int, float]:
            return values.get((u, k, speed, power), {})

        terms = []
        for power in F4_POWERS_DBM:
            if at(fast, power) and at(slow, power):
                change = stats.ratio_ci(list(at(fast, power).values()), list(at(slow, power).values()))
                terms.append(
                    f"V_max {fast:g} vs {slow:g} m/s at {power:g} dBm: {stats.format_ci(change, True)}"
                )
        if all(at(v, p) for v in F4_SPEEDS_MPS for p in (low_p, high_p)):
            high = f4_power_means({v: at(v, high_p) for v in F4_SPEEDS_MPS})
            low = f4_power_means({v: at(v, low_p) for v in F4_SPEEDS_MPS})
            if high.size and low.size:
                change = stats.ratio_ci(high, low)
                terms.append(f"P_max {high_p:g} vs {low_p:g} dBm: {stats.format_ci(change, True)}")
        if terms:
            parts.append(f"(U, K) = ({n_uavs}, {n_users}): " + ", ".join(terms))
    return "; ".join(parts)


def f4_point_estimate(
    runs: Sequence[RunData], deterministic: bool
) -> tuple[dict[int, float], str, stats.Estimate]:
    """One F4 point of one policy: its final throughputs by sample, what the samples are, mean and CI.

    :param deterministic: a scripted reference (greedy): one run's evaluation episodes are the samples.
    """
    samples, over = reference_samples(runs) if deterministic else seed_samples(runs)
    return samples, over, stats.mean_ci(list(samples.values()))


def f4_shares(results: Results) -> dict[float, stats.Estimate]:
    """SDQN's final throughput as a share of greedy's at each user speed (F4, the default U, K, P_max);
    greedy, deterministic, counts as a constant. Only the speeds where both have a run."""
    point = (DEFAULT_SCENARIO["n_uavs"], DEFAULT_SCENARIO["n_users"])
    power = DEFAULT_SCENARIO["max_tx_power_dbm"]
    shares = {}
    for speed in F4_SPEEDS_MPS:
        sdqn, greedy = (results.get(f4_key(*point, speed, power, policy)) for policy in F4_POLICIES)
        if sdqn and greedy:
            reference = reference_estimate(greedy)[0].value  # deterministic: a constant
            shares[speed] = stats.mean_ci(per_seed(sdqn, final_throughput) / reference)
    return shares


def share_of_reference(runs: Sequence[RunData], reference: Sequence[RunData]) -> stats.Estimate | None:
    """Final throughput of ``runs`` as a share of a scripted reference's (1: as good), mean and 95 % CI.

    A reference with one run per seed (the paper regime: seed s of both plays scenario 1000 + s) is
    paired by seed, over the seeds both have (the ratio of means, resampled together); a deterministic
    reference with one run (the generalization regime: the same 20 episodes for every seed) counts as a
    constant, so the CI is over ``runs``' seeds alone. None without runs on either side (or no common seed).
    """
    if not runs or not reference:
        return None
    if len(reference) < 2:
        constant = reference_estimate(reference)[0].value
        return stats.mean_ci(per_seed(runs, final_throughput) / constant)
    mine, theirs = seed_samples(runs)[0], seed_samples(reference)[0]
    common = sorted(set(mine) & set(theirs))
    if not common:
        return None
    ratio = paired_ratio(np.array([mine[s] for s in common]), np.array([theirs[s] for s in common]))
    return stats.Estimate(ratio.value + 1, ratio.low + 1, ratio.high + 1, ratio.n)


def regime_table(results: Results) -> pd.DataFrame:
    """F5's schemes and SDQN+ in both regimes (MODEL.md §13): final throughput, its share of greedy in the
    same regime (:func:`share_of_reference`) and, for the learned ones, the gain over the untrained
    network."""
    rows = []
    for key in (*F5_LEARNED, SDQN_PLUS, *F5_REFERENCES):
        for regime in REGIMES:
            runs = results.get(in_regime(key, regime))
            final = final_estimate(runs) if runs else None
            share = (
                None if key == GREEDY else share_of_reference(runs, results.get(in_regime(GREEDY, regime)))
            )
            gain = learning_gain(runs) if runs and SPECS[key].kind == "train" else None
            rows.append(
                {
                    "variant": key,
                    "label": SPECS[key].label,
                    "regime": regime,
                    "n_seeds": len(runs),
                    **_estimate_columns("final_mb", final),
                    **_estimate_columns("share_of_greedy", share),
                    **_estimate_columns("learning_gain", gain),
                }
            )
    return pd.DataFrame(rows)


def _estimate_columns(name: str, est: stats.Estimate | None) -> dict[str, float]:
    """``name``, ``name_ci_low``, ``name_ci_high`` of an estimate (NaN where there is none)."""
    if est is None:
        return {name: np.nan, f"{name}_ci_low": np.nan, f"{name}_ci_high": np.nan}
    return {name: est.value, f"{name}_ci_low": est.low, f"{name}_ci_high": est.high}


def share_row(key: str, runs: Sequence[RunData], greedy: Sequence[RunData]) -> dict[str, Any]:
    """Final throughput (mean, CI over seeds) and its share of greedy's (:func:`share_of_reference`), one
    table row.

    Why not a ratio CI that also resamples greedy's evaluation episodes: every run plays the same fixed
    evaluation episodes (MODEL.md §12), so greedy's throughput on them is one number, not a sample; its
    spread over episodes is shared by both sides and widened the interval with noise neither has
    (92 % [82, 104] against [89, 94] for the same runs in the regimes table)."""
    final = stats.mean_ci(per_seed(runs, final_throughput)) if runs else None
    share = share_of_reference(runs, greedy)
    return {
        "variant": key,
        "label": SPECS[key].label,
        "n_seeds": len(runs),
        "final_mb": final.value if final else np.nan,
        "final_ci_low": final.low if final else np.nan,
        "final_ci_high": final.high if final else np.nan,
        "share_of_greedy": share.value if share else np.nan,
        "share_ci_low": share.low if share else np.nan,
        "share_ci_high": share.high if share else np.nan,
    }


def ablation_table(results: Results) -> pd.DataFrame:
    """SDQN+, its candidates, SDQN+ v1 with one ingredient replaced or removed, and the paper's SDQN: final
    throughput and share of greedy."""
    greedy = results.get(GREEDY)
    keys = (SDQN_PLUS, *F7_ABLATIONS, SDQN)
    return pd.DataFrame([share_row(k, results.get(k), greedy) for k in keys])


def removal_table(results: Results) -> pd.DataFrame:
    """SDQN+ and SDQN+ with one ingredient removed: final throughput, share of greedy, and the change
    against SDQN+ on the seeds both have (``delta_mb``, mean and CI of the per-seed differences).

    Why paired: a seed fixes the network's initialization and the training episodes, which move the final
    throughput by about as much as some ingredients do; the difference on the same seed removes that part.
    """
    greedy = results.get(GREEDY)
    full = {run.seed: final_throughput(run) for run in results.get(SDQN_PLUS)}
    rows = []
    for key in (SDQN_PLUS, *F7_REMOVALS):
        runs = results.get(key)
        own = {run.seed: final_throughput(run) for run in runs}
        common = sorted(set(own) & set(full)) if key != SDQN_PLUS else []
        delta = stats.mean_ci([own[s] - full[s] for s in common]) if common else None
        rows.append(
            {
                **share_row(key, runs, greedy),
                "seed_min_mb": min(own.values(), default=np.nan),
                "seed_max_mb": max(own.values(), default=np.nan),
                "paired_seeds": len(common),
                "delta_mb": delta.value if delta else np.nan,
                "delta_ci_low": delta.low if delta else np.nan,
                "delta_ci_high": delta.high if delta else np.nan,
            }
        )
    return pd.DataFrame(rows)


def _eval_episodes(budget: Mapping[str, Any]) -> tuple[str, int]:
    return budget.get("eval_set", "evaluation"), budget["n_eval_episodes"]


def _scenarios(runs: Sequence[RunData]) -> set[str]:
    """The distinct scenarios (``meta.json``'s ``scenario``, as JSON) that ``runs`` played."""
    return {json.dumps(run.meta.get("scenario"), sort_keys=True) for run in runs}


def budget_table(results: Results, others: Mapping[str, Results] | None = None) -> pd.DataFrame:
    """Each SDQN+ configuration trained at another budget kept inside this folder (``others``, by default
    :meth:`Results.other_budgets`), at that budget and at this folder's, against this folder's greedy:
    only budgets evaluated on the same episodes, and only runs that each played a scenario (``meta.json``'s
    ``scenario``) this folder's runs of the configuration played. Rows: SDQN+ itself first, then by variant
    and episodes.

    Why the scenario: a run kept from before a default changed (the users' start, MODEL.md §13.2) would
    otherwise be read as a longer budget of a configuration it no longer is.
    """
    columns = ["budget", "episodes", *share_row(SDQN_PLUS, [], []).keys()]
    greedy, own = results.get(GREEDY), results.budget()
    if own is None:  # no finished run here: nothing to pair the other budgets with
        return pd.DataFrame([], columns=columns)
    others = results.other_budgets() if others is None else others
    same = [found for found in others.values() if _eval_episodes(found.budget()) == _eval_episodes(own)]
    longer = {key for found in same for key in found.runs if key in F7_LEARNED}
    by_episodes = sorted((results, *same), key=lambda found: found.budget()["episodes"])
    rows = []
    for key in sorted(longer, key=lambda k: (k != SDQN_PLUS, F7_LEARNED.index(k))):
        played = _scenarios(results.get(key))
        for found in by_episodes:
            if (runs := found.get(key)) and (found is results or not played or _scenarios(runs) <= played):
                budget = found.budget()
                row = {"budget": budget["name"], "episodes": budget["episodes"]}
                rows.append({**row, **share_row(key, runs, greedy)})
    return pd.DataFrame(rows, columns=columns)


def ladder_table(results: Results) -> pd.DataFrame:
    """Each configuration of :data:`LADDER_CONFIGS` on each rung of the ladder (MODEL.md §14.2) beside
    greedy on the same env; rows by configuration, then rung."""
    rows = []
    for config in LADDER_CONFIGS:
        for rung, greedy_key in LADDER_GREEDY.items():
            key = ladder_key(rung, config)  # L3: the generalization regime, the configuration's F7 run
            greedy = results.get(greedy_key)
            row = share_row(key, results.get(key), greedy)
            row["greedy_mb"] = reference_estimate(greedy)[0].value if greedy else np.nan
            rows.append({"config": config, "rung": rung, **row})
    return pd.DataFrame(rows)


def outage_table(outage: pd.DataFrame | None) -> pd.DataFrame:
    """F6: per (access, ρ, cluster size) the mean worst-user outage over the draws, its min, max and CI."""
    rows = []
    groups = [] if outage is None else outage.groupby(["access", "split_ratio", "cluster_size"])
    for (access, rho, n), group in groups:
        values = group["worst_user_outage"].to_numpy()
        est = stats.mean_ci(values)
        rows.append([access, rho, n, len(values), est.value, values.min(), values.max(), est.low, est.high])
    columns = ["access", "split_ratio", "cluster_size", "n_draws", "mean_outage", "min_outage", "max_outage"]
    return pd.DataFrame(rows, columns=[*columns, "ci_low", "ci_high"])


# ---------------------------------------------------------------------- T1: the claims
def scale_episodes(episodes: float, budget: Mapping[str, Any] | None) -> float:
    """An episode count of the paper's 300-episode schedule, scaled to the campaign's budget."""
    return episodes * (budget["episodes"] if budget else PAPER.episodes) / PAPER.episodes


def _metric(name: str, budget: Mapping[str, Any] | None) -> Callable[[RunData], float]:
    if name == "final":
        return final_throughput
    if name == "convergence":
        return convergence_episode
    if name == "first_interval":
        return first_interval_rate
    if name == "train_wall":
        return lambda run: float(run.meta["train_wall_s"])
    raise ValueError(f"metric={name!r} is invalid")


def early_ratio(runs: Sequence[RunData], budget: Mapping[str, Any] | None) -> stats.Estimate:
    """Per seed: throughput at episode 50 (scaled) vs at the first evaluation point; paired by seed."""
    at_50 = per_seed(runs, lambda r: throughput_at(r, scale_episodes(50, budget)))
    return paired_ratio(at_50, per_seed(runs, first_throughput))


def _mean_outage_slope(*outages: np.ndarray, axis: int = -1) -> np.ndarray:
    """Slope of the mean outage over cluster sizes 1..n (per unit of n); vectorized for the bootstrap."""
    means = np.stack([np.mean(o, axis=axis) for o in outages], axis=-1)  # [..., sizes]
    return slope(np.arange(1, len(outages) + 1, dtype=float), means)


def outage_slope(results: Results) -> stats.Estimate | None:
    """F6's trend (C12): slope of NOMA's worst-user outage over cluster size at ρ = 0.5, paired by draw."""
    runs = results.get(OUTAGE)
    if not runs:
        return None
    outage = runs[0].table(OUTAGE_CSV)
    chosen = outage[(outage["access"] == "noma") & (outage["split_ratio"] == 0.5)]
    samples = [
        g.sort_values("draw")["worst_user_outage"].to_numpy() for _, g in chosen.groupby("cluster_size")
    ]
    return stats.statistic_ci(samples, _mean_outage_slope, paired=True)  # the same draws across sizes


def evaluate_claim(claim: Claim, results: Results) -> dict[str, Any]:
    """Measure one claim: value, CI, verdict, and whether the paper's value lies in the CI.

    A claim whose runs have not finished (one of its groups has none) gets :data:`NOT_RUN`, not a verdict.
    """
    budget = results.budget()
    row: dict[str, Any] = {"id": claim.id, "claim": claim.claim, "paper": claim.paper, "source": claim.source}
    a_runs, b_runs = results.get(claim.a), results.get(claim.b)
    row.update(n_a=len(a_runs), n_b=len(b_runs), a=claim.a, b=claim.b)
    est: stats.Estimate | None = None
    paired: stats.Estimate | None = None
    above = 0
    bound = None if claim.bound is None else scale_episodes(claim.bound, budget)
    if claim.kind == "ratio" and a_runs and b_runs:
        metric = _metric(claim.metric, budget)
        est = stats.ratio_ci(per_seed(a_runs, metric), per_seed(b_runs, metric))
        verdict = stats.verdict_direction(est, claim.sign)
        if (found := paired_by_seed(a_runs, b_runs, metric)) is not None:
            paired, above = found
    elif claim.kind == "equivalence" and a_runs:
        est = early_ratio(a_runs, budget)
        verdict = stats.verdict_equivalence(est, EQUIVALENCE_MARGIN)
    elif claim.kind == "at_most" and a_runs:
        est = stats.mean_ci(per_seed(a_runs, convergence_episode))
        verdict = stats.verdict_at_most(est, bound)
    elif claim.kind == "slope" and (est := outage_slope(results)) is not None:
        row.update(n_a=est.n, a=OUTAGE)
        verdict = stats.verdict_direction(est, claim.sign)
    else:
        verdict = NOT_RUN
    compared = [runs for runs in (a_runs, b_runs) if runs]
    paired_reading = "n/a" if paired is None else stats.verdict_direction(paired, claim.sign)
    if est is not None and claim.metric == "convergence" and not all(map(learned, compared)):
        # "Episodes to converge" times the rise to a curve's own final level: with no measurable rise it
        # times noise, and a verdict on it would say nothing about learning speed.
        verdict = paired_reading = stats.INCONCLUSIVE
        row["note"] = "no measurable learning"
    percent = claim.kind in ("ratio", "equivalence")
    row.update(
        unit="relative" if percent else ("episodes" if claim.kind == "at_most" else "outage per user"),
        measured=np.nan if est is None else est.value,
        ci_low=np.nan if est is None else est.low,
        ci_high=np.nan if est is None else est.high,
        measured_text=NOT_RUN
        if est is None
        else stats.format_ci(est, percent=percent, digits=1 if percent else 3)
        + (f" ({row['note']})" if "note" in row else ""),
        verdict=verdict,
        bound=bound,
        # Supplementary (not the verdict): the same ratio over the seeds both ran, paired by seed.
        paired_measured=np.nan if paired is None else paired.value,
        paired_ci_low=np.nan if paired is None else paired.low,
        paired_ci_high=np.nan if paired is None else paired.high,
        n_paired=0 if paired is None else paired.n,
        paired_a_above=above,
        paired_reading=paired_reading,
    )
    expected = bound if claim.kind == "at_most" else claim.paper_value
    inside = (
        None if est is None or expected is None or claim.kind != "ratio" else stats.contains(est, expected)
    )
    row["paper_in_ci"] = {None: "n/a", True: "yes", False: "no"}[inside]
    return row


# ---------------------------------------------------------------------- diagnostics and bookkeeping
def column(rows: Sequence[Mapping[str, str]], name: str) -> np.ndarray:
    """One column of rows read as strings (:func:`experiments.results.read_rows`), as floats."""
    return np.array([float(r[name]) for r in rows])


def median_ci(values: np.ndarray) -> stats.Estimate:
    """Median with its 95 % bootstrap CI (the values taken as independent)."""
    return stats.statistic_ci((values,), np.median, paired=False)


def column_medians(rows: Sequence[Mapping[str, str]]) -> dict[str, float]:
    """The median of every column (NaNs left out)."""
    return {k: float(np.nanmedian([float(r[k]) for r in rows])) for k in rows[0]}


def busy_seconds(log: Sequence[Mapping[str, Any]]) -> float:
    """Seconds during which at least one campaign invocation ran (overlapping invocations count once)."""
    total, end = 0.0, -np.inf
    for start, finish in sorted((e["started"], e["finished"]) for e in log):
        total += max(0.0, finish - max(start, end))
        end = max(end, finish)
    return total


def worker_seconds(results: Results) -> float:
    """Worker time of every finished run, added up (runs in parallel count each)."""
    return sum(float(r.meta.get("wall_s", 0.0)) for rs in results.runs.values() for r in rs)


def run_seconds_by_algo(results: Results) -> dict[str, tuple[int, float]]:
    """Per ALGO: trained runs and their median wall time (train + evaluation), in ALGO order."""
    by_algo: dict[str, list[float]] = {}
    for run in (r for rs in results.runs.values() for r in rs):
        if run.meta["kind"] == "train":
            by_algo.setdefault(run.meta["algo"], []).append(
                float(run.meta["train_wall_s"]) + run.meta["eval_wall_s"]
            )
    return {algo: (len(times), statistics.median(times)) for algo, times in sorted(by_algo.items())}
