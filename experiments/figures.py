"""Figures F1–F7 and the claims table T1 from a campaign's results (MODEL.md §11, §12, §14).

``python -m experiments --no-campaign --docs docs`` (:func:`make_figures`) reads every finished run under
``results/`` and writes ``docs/figures/F<n>.png`` with the data behind each plot in ``F<n>.csv``, the
table ``T1.csv`` / ``T1.md`` and ``figures.json`` (captions, budgets, the statistics the report quotes);
:mod:`experiments.report` turns those into ``docs/RESULTS.md``. Nothing here trains or plays a policy,
and nothing here computes a statistic: the numbers are :mod:`experiments.metrics`' (its docstring defines
them), the runs each figure reads are :data:`experiments.registry.FIGURE_RUNS`.

Missing runs are not an error: a curve with fewer seeds says so in its legend, a missing variant is
listed in the caption, and a figure without any data is still written (a note in the plot).

F1, F2, F3, F5 and T1 are drawn once per regime (MODEL.md §13): ``F1.png`` in the generalization regime,
``F1_paper.png`` in the paper regime (:func:`experiments.registry.figure_id`), from the same code.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from experiments import stats
from experiments.metrics import (
    RECLUSTER_S,
    F4Point,
    ablation_table,
    budget_table,
    curve_stats,
    evaluate_claim,
    f4_point_estimate,
    f4_reading,
    ladder_table,
    outage_table,
    reference_estimate,
    regime_table,
    removal_table,
    trace_stats,
)
from experiments.registry import (
    CLAIMS,
    CSV_COLUMNS,
    DEFAULT_SCENARIO,
    F1_KEYS,
    F3_KEYS,
    F4_POLICIES,
    F4_POWERS_DBM,
    F4_SCENARIOS,
    F4_SPEEDS_MPS,
    F5_LEARNED,
    F5_REFERENCES,
    F7_ABLATIONS,
    F7_LEARNED,
    F7_REFERENCES,
    F7_REMOVALS,
    FINAL_FRACTION,
    GENERALIZATION,
    GREEDY,
    OUTAGE,
    PAIRING_TEXT,
    PAPER_REGIME,
    REGIME_FIGURES,
    REGIME_TEXT,
    SDQN,
    SDQN_PLUS,
    SPECS,
    budget_text,
    claim_in_regime,
    f4_key,
    figure_id,
    in_regime,
    ladder_keys,
    regime_keys,
    regime_of,
    split_key,
)
from experiments.results import OUTAGE_CSV, FigureInfo, Results


# ---------------------------------------------------------------------- plotting helpers
def _figure(ncols: int = 1, width: float = 7.5, height: float = 4.8) -> tuple[Figure, Any]:
    """An Agg figure outside pyplot's global state."""
    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(1, ncols)


def _save(fig: Figure, path: Path, footer: str) -> None:
    """Save with a small wrapped footer (budget and interval method), below the axes."""
    import textwrap

    width = int(fig.get_figwidth() * 19)  # characters of 6.5 pt text per line
    lines = textwrap.wrap(footer, width)
    fig.text(0.005, 0.005, "\n".join(lines), fontsize=6.5, color="0.35", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.012 + 0.03 * len(lines) * 4.8 / fig.get_figheight(), 1, 1))
    fig.savefig(path)


def _write_csv(table: pd.DataFrame, path: Path) -> None:
    table.to_csv(path, index=False, float_format="%.6g")


def _no_data(ax: Any, what: str) -> None:
    import textwrap

    text = textwrap.fill(f"no finished runs (not run yet) for {what}", 48)
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)


def _label(key: str, n: int) -> str:
    return f"{SPECS[key].label} (n={n})"


def _seed_text(counts: Mapping[str, int]) -> str:
    present = [f"{SPECS[k].label}: {n}" for k, n in counts.items() if n]
    missing = [SPECS[k].label for k, n in counts.items() if not n]
    text = "seeds per variant: " + ("; ".join(present) if present else "none")
    return text + (f". Not run yet (no finished run): {', '.join(missing)}" if missing else "")


def scenario_text(key: str) -> str:
    """The scenario of a run key, in the paper's symbols, and its regime (MODEL.md §13)."""
    kwargs = {**DEFAULT_SCENARIO, **SPECS[key].env_kwargs}
    return (
        f"U = {kwargs['n_uavs']} UAVs, K = {kwargs['n_users']} users, V_max = "
        f"{kwargs['max_user_speed_mps']:g} m/s, "
        f"P_max = {kwargs['max_tx_power_dbm']:g} dBm, {kwargs.get('channel', '3gpp')} channel, T = 180 s, "
        f"T_r = 60 s; {regime_of(key)} regime: {REGIME_TEXT[regime_of(key)]}"
    )


def _regime_title(title: str, regime: str) -> str:
    return f"{title} ({regime} regime)"


def _plot_band(ax: Any, x: Any, table: pd.DataFrame, label: str, **style: Any) -> None:
    (line,) = ax.plot(x, table["mean"], label=label, **style)
    ok = table["ci_low"].notna().to_numpy()
    if ok.any():
        ax.fill_between(
            np.asarray(x)[ok],
            table["ci_low"][ok],
            table["ci_high"][ok],
            color=line.get_color(),
            alpha=0.18,
            lw=0,
        )


def _curves(
    ax: Any,
    results: Results,
    keys: Sequence[str],
    per_seed_stats: Any = curve_stats,
    x: str = "episode",
) -> tuple[pd.DataFrame, dict[str, int]]:
    """Plot one mean ± CI band per variant (``per_seed_stats`` of its runs against column ``x``)."""
    frames, counts = [], {}
    for key in keys:
        runs = results.get(key)
        counts[key] = len(runs)
        table = per_seed_stats(runs)
        if len(table):
            _plot_band(ax, table[x], table, _label(key, len(runs)))
        frames.append(table.assign(variant=key, label=SPECS[key].label, interval_over="seeds"))
    return pd.concat(frames, ignore_index=True), counts


LEGEND_INSIDE_MAX = 8
"""Legend entries that fit inside the axes; a longer legend goes below them (it would hide the curves)."""
LEGEND_BELOW_WIDTH = 110
"""Characters of a legend label below the axes per line (7 pt text in an 8.5 in wide figure)."""


def _finish_axes(ax: Any, xlabel: str, ylabel: str, title: str, empty: bool) -> None:
    if empty:
        _no_data(ax, title)
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if len(handles) > LEGEND_INSIDE_MAX:  # below the axes, long labels wrapped to the figure's width
        import textwrap

        labels = [textwrap.fill(label, LEGEND_BELOW_WIDTH) for label in labels]
        ax.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.12), frameon=False)
    elif handles:
        ax.legend(fontsize=7.5, loc="best")


CURVE_Y = "evaluation throughput Σ_t R(t) (Mb)"
INTERVAL_FOOTER = f"line: mean over seeds; band: {stats.INTERVAL_METHOD}"


# ---------------------------------------------------------------------- F1
def figure_f1(results: Results, out: Path, regime: str = GENERALIZATION) -> FigureInfo:
    name, keys = figure_id("F1", regime), regime_keys(F1_KEYS, regime)
    fig, ax = _figure()
    data, counts = _curves(ax, results, keys)
    title = _regime_title("F1: SDQN training, NOMA vs OMA, learning rates 1e-3 and 1e-2", regime)
    _finish_axes(ax, "training episode", CURVE_Y, title, not any(counts.values()))
    budget = budget_text(results.budget())
    _save(fig, out / f"{name}.png", f"{budget}; {INTERVAL_FOOTER}")
    _write_csv(data, out / f"{name}.csv")
    caption = (
        f"**{name}.** Evaluation throughput (Σ_t R(t) of a test episode, mean over the fixed evaluation "
        "episodes) "
        f"vs training episode for SDQN with NOMA and with OMA (FDMA), at the paper's learning rates 1e-3 "
        f"and 1e-2 (same hyperparameters otherwise). Scenario: {scenario_text(keys[0])}. {budget}. "
        f"{_seed_text(counts)}. Line: mean over training seeds; band: {stats.INTERVAL_METHOD}."
    )
    return FigureInfo(name, title, caption, f"{name}.png", f"{name}.csv", counts)


# ---------------------------------------------------------------------- F2
def _f2_pick(later: pd.DataFrame) -> tuple[int, list[int], int]:
    """UAV with a 2-user cluster for the most time steps (later model), its two most-served users, that "
    "time."""
    users = later[later["kind"] == "user"]
    sizes = users.groupby(["t_s", "serving"]).size().unstack(fill_value=0)  # [t, uav]
    two = (sizes == 2).sum(axis=0)
    uav = int(two.idxmax()) if two.max() > 0 else int((sizes - 2).abs().sum(axis=0).idxmin())
    served = users[users["serving"] == uav].groupby("index").size().sort_values(ascending=False)
    return uav, [int(k) for k in served.index[:2]], int(two.get(uav, 0))


def _track(trajectory: pd.DataFrame, kind: str, index: int) -> pd.DataFrame:
    return trajectory[(trajectory["kind"] == kind) & (trajectory["index"] == index)]


def _street_bands(ax: Any, area_m: float = 1000.0, pitch_m: float = 100.0, width_m: float = 20.0) -> None:
    for start in np.arange(0.0, area_m, pitch_m):  # MODEL.md §3: streets on a 100 m pitch, 20 m wide
        ax.axvspan(start, start + width_m, color="0.93", lw=0, zorder=0)
        ax.axhspan(start, start + width_m, color="0.93", lw=0, zorder=0)


def figure_f2(results: Results, out: Path, regime: str = GENERALIZATION) -> FigureInfo:
    name, key = figure_id("F2", regime), in_regime(SDQN, regime)
    runs = [r for r in results.get(key) if len(r.trajectories()) >= 2]
    fig, (plan, height) = _figure(ncols=2, width=11.0, height=5.0)
    title = _regime_title("F2: trajectory of a UAV serving a 2-user cluster", regime)
    counts = {key: len(runs)}
    rows, extra = [], {}
    if runs:
        run = runs[0]
        tables = {episode: pd.read_csv(path) for episode, path in run.trajectories()[:2]}
        early_ep, later_ep = sorted(tables)
        uav, users, steps_two = _f2_pick(tables[later_ep])
        _street_bands(plan)
        for user in users:
            track = _track(tables[later_ep], "user", user)
            plan.plot(track["x_m"], track["y_m"], color="0.45", lw=1.2, ls=":")
            plan.plot(track["x_m"].iloc[-1], track["y_m"].iloc[-1], "x", color="0.3")
        for episode, style in ((early_ep, "--"), (later_ep, "-")):
            track = _track(tables[episode], "uav", uav)
            label = f"model after {episode:g} episodes"
            plan.plot(track["x_m"], track["y_m"], style, lw=1.6, label=label)
            plan.plot(track["x_m"].iloc[0], track["y_m"].iloc[0], "o", color="k", ms=4)
            height.plot(track["t_s"], track["z_m"], style, lw=1.6, label=label)
            rows.append(track.assign(checkpoint_episode=episode))
        for user in users:
            rows.append(_track(tables[later_ep], "user", user).assign(checkpoint_episode=later_ep))
        shown = pd.concat(rows)
        centre = (shown[["x_m", "y_m"]].max() + shown[["x_m", "y_m"]].min()) / 2
        half = max(float((shown[["x_m", "y_m"]].max() - shown[["x_m", "y_m"]].min()).max()) / 2 + 60, 150)
        plan.set(
            xlim=(centre["x_m"] - half, centre["x_m"] + half),
            ylim=(centre["y_m"] - half, centre["y_m"] + half),
        )
        plan.set_aspect("equal")
        extra = {
            "seed": run.seed,
            "uav": uav,
            "users": users,
            "steps_with_two": steps_two,
            "episodes": [early_ep, later_ep],
        }
    else:
        _no_data(plan, title)
    fig.suptitle(title, fontsize=11)
    plan.set(xlabel="x (m)", ylabel="y (m)", title="(a) plan view (users dotted, × = at the end)")
    height.set(xlabel="t (s)", ylabel="altitude h (m)", title="(b) altitude profile", ylim=(20, 150))
    for ax in (plan, height):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    budget = results.budget()
    _save(
        fig,
        out / f"{name}.png",
        f"{budget_text(budget)}; training seed {extra.get('seed', 'n/a')}, evaluation episode 1",
    )
    columns = ["checkpoint_episode", "t_s", "kind", "index", "x_m", "y_m", "z_m", "serving"]
    data = pd.concat(rows, ignore_index=True)[columns] if rows else pd.DataFrame(columns=columns)
    _write_csv(data, out / f"{name}.csv")
    if extra:
        what = (
            f"UAV {extra['uav']} of training seed {extra['seed']}, which serves exactly 2 users during "
            f"{extra['steps_with_two']} of the episode's time steps with the later model (users "
            f"{extra['users']}, "
            f"the two it serves longest, dotted; re-clustering at 60 and 120 s may change its cluster)"
        )
        early, later = extra["episodes"]
        models = f"the SDQN models saved after {early:g} and {later:g} training episodes"
    else:
        what, models = "no run with both trajectory files (not run yet)", "n/a"
    caption = (
        f"**{name}.** Plan view (a) and altitude profile (b) in the first evaluation episode (seed 10000) of "
        f"{what}, "
        f"flown by {models} (the paper's 100 and 250 of 300, scaled to the budget). Scenario: "
        f"{scenario_text(key)}. {budget_text(budget)}. One seed (a trajectory, not a statistic)."
    )
    return FigureInfo(name, title, caption, f"{name}.png", f"{name}.csv", counts, extra)


# ---------------------------------------------------------------------- F3
def figure_f3(results: Results, out: Path, regime: str = GENERALIZATION) -> FigureInfo:
    name, keys = figure_id("F3", regime), regime_keys(F3_KEYS, regime)
    fig, ax = _figure()
    data, counts = _curves(ax, results, keys, trace_stats, x="t_s")
    t_end = float(data["t_s"].max()) if len(data) else 0.0
    for t in (RECLUSTER_S, 2 * RECLUSTER_S):
        if t <= t_end:  # re-clustering instants inside the episode
            ax.axvline(t, color="0.5", lw=0.8, ls="--")
    title = _regime_title("F3: sum rate in a test episode, with and without re-clustering", regime)
    _finish_axes(ax, "t (s)", "sum rate R(t) (kb/s)", title, not any(counts.values()))
    budget = budget_text(results.budget())
    _save(fig, out / f"{name}.png", f"final models; {budget}; {INTERVAL_FOOTER}")
    _write_csv(data, out / f"{name}.csv")
    caption = (
        f"**{name}.** Sum rate R(t) per time step of the final models (end of training) in the test "
        "episodes: SDQN with "
        "re-clustering every 60 s (vertical dashed lines: t = 60 and 120 s), SDQN with the t = 0 clusters "
        "kept, and mutual learning "
        f"(shared DQN, equal clusters of K/U = 2). Per seed, R(t) is averaged over the fixed evaluation "
        f"episodes. Scenario: {scenario_text(keys[0])}. {budget}. {_seed_text(counts)}. Line: mean over "
        f"training seeds; band: {stats.INTERVAL_METHOD}."
    )
    return FigureInfo(name, title, caption, f"{name}.png", f"{name}.csv", counts)


# ---------------------------------------------------------------------- F4
def _plot_f4_curve(
    ax: Any, points: Sequence[tuple[float, stats.Estimate]], policy: str, power: float
) -> None:
    """One policy at one P_max: SDQN solid circles, greedy dashed squares, one colour per P_max."""
    if not points:
        return
    x = [speed for speed, _ in points]
    y = np.array([e.value for _, e in points])
    err = np.nan_to_num(np.vstack([y - [e.low for _, e in points], [e.high for _, e in points] - y]))
    greedy = policy == "greedy"
    style = {"linestyle": "--", "marker": "s", "alpha": 0.6} if greedy else {"marker": "o"}
    color = {min(F4_POWERS_DBM): "tab:blue", max(F4_POWERS_DBM): "tab:orange"}[power]
    label = f"{'greedy' if greedy else 'SDQN'}, P_max = {power:g} dBm"
    ax.errorbar(x, y, yerr=err, capsize=3, color=color, label=label, **style)


def figure_f4(results: Results, out: Path) -> FigureInfo:
    fig, axes = _figure(ncols=len(F4_SCENARIOS), width=11.0, height=4.6)
    rows, counts = [], {}
    values: dict[str, dict[F4Point, dict[int, float]]] = {policy: {} for policy in F4_POLICIES}
    for ax, (n_uavs, n_users) in zip(axes, F4_SCENARIOS, strict=True):
        for policy, power in ((policy, power) for policy in F4_POLICIES for power in F4_POWERS_DBM):
            points = []
            for speed in F4_SPEEDS_MPS:
                key = f4_key(n_uavs, n_users, speed, power, policy)
                runs = results.get(key)
                counts[key] = len(runs)
                if not runs:
                    continue
                samples, over, est = f4_point_estimate(runs, deterministic=policy == "greedy")
                values[policy][(n_uavs, n_users, speed, power)] = samples
                points.append((speed, est))
                rows.append(
                    [
                        n_uavs,
                        n_users,
                        speed,
                        power,
                        len(runs),
                        est.value,
                        est.low,
                        est.high,
                        policy,
                        over,
                        key,
                    ]
                )
            _plot_f4_curve(ax, points, policy, power)
        ax.set_xticks(F4_SPEEDS_MPS)
        ax.set_xlim(0, max(F4_SPEEDS_MPS) * 1.08)
        ax.set_yscale("log")  # greedy sits an order of magnitude above SDQN
        title = f"U = {n_uavs}, K = {n_users}"
        _finish_axes(
            ax, "maximum user speed V_max (m/s)", "final test throughput (Mb, log scale)", title, not rows
        )
    data = pd.DataFrame(rows, columns=[*CSV_COLUMNS["F4"], "variant"])
    budget = budget_text(results.budget())
    _save(fig, out / "F4.png", f"{budget}; error bars: {stats.INTERVAL_METHOD}")
    _write_csv(data, out / "F4.csv")
    sdqn = [len(samples) for samples in values["sdqn"].values()]
    seeds = f"{min(sdqn)}–{max(sdqn)}" if sdqn else "none"
    missing = sum(1 for n in counts.values() if not n)
    readings = [
        f"{name}: {text}"
        for name, text in (
            ("SDQN (CIs over seeds)", f4_reading(values["sdqn"])),
            ("greedy (CIs over the evaluation episodes)", f4_reading(values["greedy"])),
        )
        if text
    ]
    reading = f" Reading, as ratios of mean final throughput: {'. '.join(readings)}." if readings else ""
    caption = (
        "**F4.** Final test throughput of SDQN (mean of the evaluation points after 5/6 of training; solid) "
        "and of the greedy reference (dashed, beyond the paper, as in F5) vs the "
        f"users' maximum speed V_max, for P_max = {', '.join(f'{p:g}' for p in F4_POWERS_DBM)} dBm, with "
        "(U, K) = (3, 6) and (4, 10); every SDQN point is its own training; log scale. R_QoS = 0.15 kb/s "
        'for every P_max (the paper\'s "selected as per P_max" gives no rule). '
        f"{budget}. SDQN seeds per point: {seeds} (the (3, 6), 10 m/s, 29 dBm point is F1's SDQN, with its "
        "seeds, and F5's greedy)"
        f"{f'; {missing} of {len(counts)} points have no finished run' if missing else ''}. "
        f"Error bars: {stats.INTERVAL_METHOD} (greedy, deterministic: over the 20 evaluation episodes)."
        f"{reading}"
    )
    return FigureInfo("F4", "F4: throughput vs user speed", caption, "F4.png", "F4.csv", counts)


# ---------------------------------------------------------------------- F5
def _reference_lines(
    ax: Any, results: Results, keys: Sequence[str], x_max: float, counts: dict[str, int]
) -> list[pd.DataFrame]:
    """Horizontal mean ± CI bands of scripted references (CI over seeds, else over evaluation episodes)."""
    frames = []
    for key, style in zip(keys, (":", "-.", "--"), strict=True):
        runs = results.get(key)
        counts[key] = len(runs)
        if not runs:
            continue
        est, over = reference_estimate(runs)
        table = pd.DataFrame(
            {
                "episode": [0.0, x_max],
                "n_seeds": len(runs),
                "mean": est.value,
                "ci_low": est.low,
                "ci_high": est.high,
            }
        )
        _plot_band(
            ax,
            table["episode"],
            table,
            f"{SPECS[key].label} (CI over {over})",
            ls=style,
            color="0.3" if key != GREEDY else "k",
        )
        frames.append(table.assign(variant=key, label=SPECS[key].label, interval_over=over))
    return frames


def _schemes_figure(
    results: Results, out: Path, name: str, title: str, learned: Sequence[str], references: Sequence[str]
) -> tuple[dict[str, int], str]:
    """Learning curves of ``learned`` with ``references`` as horizontal lines: ``<name>.png`` and ``.csv``.

    :return: seeds per run key, and the budget's text.
    """
    n_entries = len(learned) + len(references)
    below = 0.17 * n_entries if n_entries > LEGEND_INSIDE_MAX else 0.0  # in: room for a legend below
    fig, ax = _figure(width=8.5, height=5.2 + below)
    data, counts = _curves(ax, results, learned)
    x_max = max([float(data["episode"].max())] if len(data) else [1.0])
    frames = [data, *_reference_lines(ax, results, references, x_max, counts)]
    _finish_axes(ax, "training episode", CURVE_Y, title, not any(counts.values()))
    budget = budget_text(results.budget())
    _save(fig, out / f"{name}.png", f"{budget}; {INTERVAL_FOOTER}; references: horizontal lines")
    _write_csv(pd.concat(frames, ignore_index=True), out / f"{name}.csv")
    return counts, budget


def figure_f5(results: Results, out: Path, regime: str = GENERALIZATION) -> FigureInfo:
    name, learned = figure_id("F5", regime), regime_keys(F5_LEARNED, regime)
    title = _regime_title("F5: trajectory / learning schemes", regime)
    references = regime_keys(F5_REFERENCES, regime)
    counts, budget = _schemes_figure(results, out, name, title, learned, references)
    if regime == PAPER_REGIME:
        bands = (
            f"references, one run per training seed on that seed's scenario: band = {stats.INTERVAL_METHOD}"
        )
    else:
        bands = "deterministic references (one run): band = 95 % bootstrap CI over the evaluation episodes"
    caption = (
        f"**{name}.** Evaluation throughput vs training episode of the learning schemes: independent DQN "
        "(one network "
        "and buffer per UAV, same compute), SDQN-2D (fixed 100 m altitude), mutual learning (equal "
        "clusters), "
        "SDQN-3D without masking (invalid actions penalized), SDQN-3D, and sb3-contrib MaskablePPO on the "
        "same "
        f"env and budget; horizontal lines: the scripted references circular (100 m round the cluster "
        "centroid), greedy (one-step look-ahead on the mean channel, the model-based reference) and random "
        "valid "
        f"actions, evaluated on the same episodes. Scenario: {scenario_text(learned[0])}. {budget}. "
        f"{_seed_text(counts)}. Learned: mean over training seeds, band {stats.INTERVAL_METHOD}; "
        f"{bands}."
    )
    return FigureInfo(name, title, caption, f"{name}.png", f"{name}.csv", counts)


# ---------------------------------------------------------------------- F7 (beyond the paper: SDQN+)
def figure_f7(results: Results, out: Path) -> FigureInfo:
    title = "F7: SDQN+ (beyond the paper)"
    counts, budget = _schemes_figure(results, out, "F7", title, F7_LEARNED, F7_REFERENCES)
    ablation = ablation_table(results)
    _write_csv(ablation, out / "F7_ablation.csv")
    removals = _removals_figure(results, out)
    ladder = ladder_table(results)
    _write_csv(ladder, out / "ladder.csv")
    for key in (*F7_REMOVALS, *F7_ABLATIONS, *ladder_keys()):
        counts[key] = len(results.get(key))
    caption = (
        "**F7.** Evaluation throughput vs training episode of SDQN+ (zoo_configs/sdqn_plus.yml: "
        "own-turn bootstrapping, a branching dueling head, users' offsets at 1 per 50 m and a set encoder "
        "of the own users, cluster size and time-to-go in the state, a per-agent potential on own turns, "
        "a local reward, advantage learning, ε reaching 0 at half the budget, Double DQN, Huber loss; "
        "MODEL.md §14), SDQN+ v1 (zoo_configs/sdqn_plus_v1.yml: action-mean "
        "shaping, no set encoder) and its candidates, the paper's SDQN and MaskablePPO; horizontal "
        "lines: circular, random and greedy on the same episodes. Scenario: "
        f"{scenario_text(SDQN)}. {budget}. {_seed_text({k: counts[k] for k in F7_LEARNED})}. Learned: "
        f"mean over training seeds, band {stats.INTERVAL_METHOD}; references: 95 % bootstrap CI over the "
        "evaluation episodes."
    )
    extra = {
        "ablation": ablation.to_dict("records"),
        "removals": removals.to_dict("records"),
        "ladder": ladder.to_dict("records"),
        "budgets": _budgets_figure(results, out).to_dict("records"),
    }
    return FigureInfo("F7", title, caption, "F7.png", "F7.csv", counts, extra)


def _removals_figure(results: Results, out: Path) -> pd.DataFrame:
    """SDQN+ with one ingredient removed (:func:`removal_table`): ``F7_removals.{png,csv}``, each removal's
    change against SDQN+ on the same seeds (bar: mean, whiskers: 95 % CI where two or more seeds pair)."""
    table = removal_table(results)
    rows = table[table["paired_seeds"] > 0]
    fig, ax = _figure(height=1.6 + 0.45 * max(len(rows), 1))
    y = np.arange(len(rows))[::-1]
    low = (rows["delta_mb"] - rows["delta_ci_low"]).fillna(0.0)
    high = (rows["delta_ci_high"] - rows["delta_mb"]).fillna(0.0)
    ax.barh(y, rows["delta_mb"], xerr=np.vstack([low, high]), color="tab:red", alpha=0.7, capsize=3)
    names = [f"− {split_key(k)[1].removeprefix('sdqn_plus_minus_').replace('_', ' ')} ({n} seed(s))"
             for k, n in zip(rows["variant"], rows["paired_seeds"], strict=True)]  # fmt: skip
    ax.set_yticks(y, names, fontsize=8)
    ax.axvline(0.0, color="0.3", lw=0.8)
    full = table.iloc[0]  # SDQN+: its own seeds around their mean, the size of one seed's luck
    if full["n_seeds"] >= 2:
        spread = (full["seed_min_mb"] - full["final_mb"], full["seed_max_mb"] - full["final_mb"])
        ax.axvspan(*spread, color="0.6", alpha=0.3, lw=0, label="SDQN+'s seeds around their mean")
    title = "F7: SDQN+ with one ingredient removed"
    _finish_axes(ax, "change in final throughput vs SDQN+, same seed (Mb)", "", title, not len(rows))
    _save(
        fig,
        out / "F7_removals.png",
        "bar: mean over the seeds both have; whiskers: 95 % percentile bootstrap",
    )
    _write_csv(table, out / "F7_removals.csv")
    return table


def _budgets_figure(results: Results, out: Path) -> pd.DataFrame:
    """SDQN+ configurations trained for longer (:meth:`Results.other_budgets`, rows of :func:`budget_table`):
    ``F7_budgets.{png,csv}`` (their curves against greedy's band, by episode and by share of the budget) and
    ``F7_budgets_table.csv`` (final throughput and share of greedy per configuration and budget).

    Why the second panel: ε decays over the same share of every budget (``exploration_fraction``), so
    curves that overlay there follow the exploration schedule, not the number of updates.
    """
    others = results.other_budgets()
    table = budget_table(results, others)
    fig, (by_episode, by_share) = _figure(ncols=2, width=12.0)
    found = {**others, **({results.budget()["name"]: results} if results.budget() else {})}
    frames = []
    for key, name, episodes in zip(table["variant"], table["budget"], table["episodes"], strict=True):
        runs = found[name].get(key)
        curve = curve_stats(runs)
        short = SPECS[key].label if key == SDQN_PLUS else split_key(key)[1]  # full labels crowd the axes
        label = f"{short}, {episodes} episodes ({len(runs)} seeds)"
        _plot_band(by_episode, curve["episode"], curve, label)
        _plot_band(by_share, curve["episode"] / episodes, curve, label)
        frames.append(curve.assign(variant=key, label=SPECS[key].label, budget=name, interval_over="seeds"))
    x_max = float(table["episodes"].max()) if len(table) else 1.0
    frames += _reference_lines(by_episode, results, F7_REFERENCES, x_max, {})
    _reference_lines(by_share, results, F7_REFERENCES, 1.0, {})
    by_share.axvline(FINAL_FRACTION, color="0.5", lw=0.8, ls=":")
    by_share.text(
        FINAL_FRACTION, 0.02, " final window", transform=by_share.get_xaxis_transform(), fontsize=7.5
    )
    _finish_axes(by_episode, "training episode", CURVE_Y, "F7: SDQN+ by training budget", not len(table))
    _finish_axes(
        by_share, "share of the training budget", CURVE_Y,
        "the same curves by share of the budget", not len(table),
    )  # fmt: skip
    _save(fig, out / "F7_budgets.png", f"{INTERVAL_FOOTER}; references: horizontal lines")
    _write_csv(pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(), out / "F7_budgets.csv")
    _write_csv(table, out / "F7_budgets_table.csv")
    return table


# ---------------------------------------------------------------------- F6
def figure_f6(results: Results, out: Path) -> FigureInfo:
    runs = results.get(OUTAGE)
    fig, ax = _figure()
    table = outage_table(runs[0].table(OUTAGE_CSV) if runs else None)
    for (access, rho), group in table.groupby(["access", "split_ratio"]) if len(table) else []:
        err = np.vstack(
            [group["mean_outage"] - group["min_outage"], group["max_outage"] - group["mean_outage"]]
        )
        label = f"NOMA, ρ = {rho:g}" if access == "noma" else f"OMA control (FDMA), ρ = {rho:g}"
        offset = {0.25: -0.12, 0.5: 0.0, 0.75: 0.12}.get(rho, 0.0) + (0.06 if access == "oma" else 0.0)
        ax.errorbar(
            group["cluster_size"] + offset, group["mean_outage"], yerr=err, marker="o", capsize=3,
            ls="--" if access == "oma" else "-", label=label,
        )  # fmt: skip
    title = "F6: worst-user outage vs NOMA cluster size"
    _finish_axes(ax, "users in the cluster n", "mean worst-user outage probability", title, not len(table))
    draws = int(table["n_draws"].iloc[0]) if len(table) else 0
    fading = runs[0].meta["budget"]["outage_fading"] if runs else 0
    _save(
        fig,
        out / "F6.png",
        f"{draws} Monte-Carlo draws × {fading} fading realizations; bars: min/max over draws",
    )
    _write_csv(table, out / "F6.csv")
    caption = (
        "**F6.** Outage probability of the worst user (lowest rate) of one single-carrier NOMA cluster of "
        "n users, "
        f"mean over {draws} Monte-Carlo draws (error bars: min and max over the draws, as in the paper). A "
        "draw: "
        f"one UAV at altitude U(20, 150) m, n users uniform within 300 m of its ground point, {fading} "
        "Rayleigh "
        "fading realizations; P_max = 29 dBm at full level split geometrically with ratio ρ, SIC in "
        "ascending "
        "equivalent gain, R_QoS = 0.15 kb/s, 3GPP channel, no other UAV. The OMA control (FDMA, B/n each, "
        "same "
        f"split) separates NOMA's power split from the mere growth of the minimum over more users. Pure "
        f"simulation, no training (experiments/outage.py)."
    )
    return FigureInfo("F6", title, caption, "F6.png", "F6.csv", {OUTAGE: len(runs)})


# ---------------------------------------------------------------------- T1: the claims
def table_t1(results: Results, out: Path, regime: str = GENERALIZATION) -> FigureInfo:
    name = figure_id("T1", regime)
    rows = [evaluate_claim(claim_in_regime(c, regime), results) for c in CLAIMS]
    table = pd.DataFrame(rows)
    _write_csv(table, out / f"{name}.csv")
    lines = [
        "| id | claim | paper | measured [95 % CI] | verdict | paper value in CI | seeds (a, b) | "
        "paired by seed [95 % CI], pairs with a above b (reading) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        seeds = f"{r['n_a']}, {r['n_b']}" if r["b"] else f"{r['n_a']}"
        lines.append(
            f"| {r['id']} | {r['claim']} | {r['paper']} | {r['measured_text']} | **{r['verdict']}** | "
            f"{r['paper_in_ci']} | {seeds} | {_paired_text(r)} |"
        )
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")
    counts = {k: len(results.get(k)) for r in rows for k in (r["a"], r["b"]) if k and k != OUTAGE}
    caption = (
        f"**{name}.** The paper's claims (MODEL.md §11) against this campaign, in the {regime} regime "
        f"({REGIME_TEXT[regime]}). Ratios are mean(a)/mean(b) − 1 "
        f"over training seeds of per-seed values; {stats.INTERVAL_METHOD}, the groups resampled "
        f"independently (C10: paired by seed; C12: paired over the Monte-Carlo draws; F6's simulation has "
        f"no scenario, so C12 is the same row in both regimes). A claim whose runs have not finished reads "
        f"'not run yet' instead of a verdict. The last column is supplementary, not the verdict: the same "
        f"ratio over the seeds both groups ran, each seed's pair resampled together, and what the verdict "
        f"rule would read on that interval, and in how many pairs a is above b (with 5 pairs a percentile "
        f"bootstrap has 126 distinct resamples and tends to be too narrow: the count shows a pair that goes "
        f"the other way); {PAIRING_TEXT[regime]}. {budget_text(results.budget())}."
    )
    title = _regime_title("T1: claims", regime)
    return FigureInfo(name, title, caption, f"{name}.md", f"{name}.csv", counts, {"rows": rows})


def _paired_text(row: Mapping[str, Any]) -> str:
    """T1's supplementary cell: ``+9.7 % [+5.3, +11.6], a above b in 5 of 5 pairs (holds)``, or – without
    two groups."""
    if not row["n_paired"]:
        return "–"
    est = stats.Estimate(row["paired_measured"], row["paired_ci_low"], row["paired_ci_high"], row["n_paired"])
    counts = f"a above b in {row['paired_a_above']} of {row['n_paired']} pairs"
    return f"{stats.format_ci(est, percent=True)}, {counts} ({row['paired_reading']})"


# ---------------------------------------------------------------------- the regimes side by side
def table_regimes(results: Results, out: Path) -> FigureInfo:
    """F5's schemes and SDQN+ in both regimes: final throughput, share of greedy, gain over the untrained
    network."""
    table = regime_table(results)
    _write_csv(table, out / "regimes.csv")
    keys = [in_regime(key, regime) for key, regime in zip(table["variant"], table["regime"], strict=True)]
    counts = {key: len(results.get(key)) for key in keys}
    caption = (
        "**Regimes.** F5's schemes and SDQN+ (F7) in the paper regime and in the generalization regime "
        "(MODEL.md §13): "
        "final throughput (mean over training seeds, "
        f"{stats.INTERVAL_METHOD}); its share of greedy's in the same regime (paper regime: paired by "
        "training seed, as seed s of both plays scenario 1000 + s; generalization regime: greedy's one "
        "deterministic run counts as a constant); and, for the learned schemes, the final throughput vs the "
        f"first (untrained) evaluation point, paired by seed. {budget_text(results.budget())}."
    )
    rows = table.to_dict("records")
    return FigureInfo(
        "regimes", "The regimes side by side", caption, "regimes.csv", "regimes.csv", counts, {"rows": rows}
    )


# ---------------------------------------------------------------------- entry point
_REGIME_FUNCTIONS: dict[str, Callable[..., FigureInfo]] = {
    "F1": figure_f1,
    "F2": figure_f2,
    "F3": figure_f3,
    "F5": figure_f5,
    "T1": table_t1,
}
FIGURE_FUNCTIONS: dict[str, Callable[[Results, Path], FigureInfo]] = {
    "F1": figure_f1,
    "F2": figure_f2,
    "F3": figure_f3,
    "F4": figure_f4,
    "F5": figure_f5,
    "F6": figure_f6,
    "F7": figure_f7,
    "T1": table_t1,
    **{
        figure_id(f, PAPER_REGIME): functools.partial(_REGIME_FUNCTIONS[f], regime=PAPER_REGIME)
        for f in REGIME_FIGURES
    },
    "regimes": table_regimes,
}


def make_figures(results_dir: Path, docs_dir: Path) -> dict[str, FigureInfo]:
    """Write every figure and T1 into ``docs_dir/figures`` and their summary ``figures.json``."""
    results = Results.load(results_dir)
    out = docs_dir / "figures"
    out.mkdir(parents=True, exist_ok=True)
    infos = {name: function(results, out) for name, function in FIGURE_FUNCTIONS.items()}
    summary = {name: dataclasses_asdict(info) for name, info in infos.items()}
    (out / "figures.json").write_text(json.dumps(summary, indent=2, default=_json_default))
    return infos


def dataclasses_asdict(info: FigureInfo) -> dict[str, Any]:
    import dataclasses

    return dataclasses.asdict(info)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return str(value)
