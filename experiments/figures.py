"""Figures F1–F6 and the claims table T1 from a campaign's results (MODEL.md §11, §12).

``python -m experiments.figures --results results --docs docs`` reads every finished run under
``results/`` and writes ``docs/figures/F<n>.png`` with the data behind each plot in ``F<n>.csv``, the
table ``T1.csv`` / ``T1.md`` and ``figures.json`` (captions, budgets, the statistics the report quotes);
:mod:`experiments.report` turns those into ``docs/RESULTS.md``. Nothing here trains or plays a policy.

Per-seed numbers (the bootstrap's unit, :mod:`experiments.stats`):

- *evaluation throughput* at a checkpoint: the mean over the fixed evaluation episodes;
- *final throughput*: the mean of the evaluation points after 5/6 of the budget (episodes 260–300 of 300:
  ε = 0 from episode 250 on, so these are the converged policy); a scripted policy's single evaluation;
- *episodes to converge*: the first evaluation point whose trailing mean over 3 points reaches 90 % of
  the run's final throughput;
- *first-interval sum rate*: the final model's mean R(t) over t < T_r = 60 s (F3 traces).

Missing runs are not an error: a curve with fewer seeds says so in its legend, a missing variant is
listed in the caption, and a figure without any data is still written (a note in the plot).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from experiments import stats
from experiments.campaign import (
    DEFAULT_SCENARIO,
    DONE,
    F4_POLICIES,
    F4_POWERS_DBM,
    F4_SCENARIOS,
    F4_SPEEDS_MPS,
    FINAL_FRACTION,
    META,
    RUNS,
    SPECS,
    f4_key,
)
from experiments.check import COLUMNS

CONVERGENCE_LEVEL = 0.9
CONVERGENCE_WINDOW = 3
EQUIVALENCE_MARGIN = 0.10
"""|relative change| below which "no learning" counts as no change (claim C10)."""
RECLUSTER_S = 60.0
PAPER_EPISODES = 300


# ---------------------------------------------------------------------- reading results
@dataclass(frozen=True)
class RunData:
    """One finished run: its metadata and evaluation files."""

    seed: int
    meta: dict[str, Any]
    folder: Path

    @property
    def curve(self) -> pd.DataFrame:
        return pd.read_csv(self.folder / "eval_curve.csv")

    @property
    def episodes(self) -> int:
        return int(self.meta["budget"]["episodes"])

    def table(self, name: str) -> pd.DataFrame | None:
        path = self.folder / name
        return pd.read_csv(path) if path.is_file() else None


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
            meta = json.loads((folder / META).read_text())
            key = f"{meta['figure']}/{meta['variant']}"
            found.setdefault(key, []).append(RunData(int(meta["seed"]), meta, folder))
        for runs in found.values():
            runs.sort(key=lambda r: r.seed)
        return cls(root, found)

    def get(self, key: str) -> list[RunData]:
        return self.runs.get(key, [])

    def budget(self) -> dict[str, Any] | None:
        for runs in self.runs.values():
            return runs[0].meta["budget"]
        return None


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
    trace = run.table("trace.csv")
    if trace is None:
        raise ValueError(f"{run.folder}: no trace.csv")
    early = trace[trace["t_s"] < RECLUSTER_S].drop(columns="t_s")
    return float(early.to_numpy().mean())


def first_throughput(run: RunData) -> float:
    """Evaluation throughput at the first evaluation point (before learning starts)."""
    return float(run.curve["mean_throughput_mb"].iloc[0])


def throughput_at(run: RunData, episode: float) -> float:
    """Evaluation throughput at the evaluation point nearest to ``episode``."""
    curve = run.curve
    row = (curve["episode"] - episode).abs().idxmin()
    return float(curve.loc[row, "mean_throughput_mb"])


def per_seed(runs: Sequence[RunData], metric: Callable[[RunData], float]) -> np.ndarray:
    return np.array([metric(r) for r in runs], dtype=float)


def learning_gain(runs: Sequence[RunData]) -> stats.Estimate:
    """Final throughput vs the first evaluation point (the untrained network), paired by seed."""
    final = per_seed(runs, final_throughput)
    first = per_seed(runs, first_throughput)
    return stats.statistic_ci((final, first), _ratio_of_means, paired=True)


def learned(runs: Sequence[RunData]) -> bool:
    """Whether the learning gain's 95 % CI lies above 0 (needs ≥ 2 seeds)."""
    gain = learning_gain(runs)
    return gain.has_ci and gain.low > 0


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


# ---------------------------------------------------------------------- plotting helpers
@dataclass
class FigureInfo:
    """What the report needs to know about one written figure."""

    id: str
    title: str
    caption: str
    png: str
    csv: str
    runs: dict[str, int]
    """Run key → seeds found."""
    extra: dict[str, Any] = field(default_factory=dict)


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
    ax.text(0.5, 0.5, f"no finished runs for {what}", ha="center", va="center", transform=ax.transAxes)


def _label(key: str, n: int) -> str:
    return f"{SPECS[key].label} (n={n})"


def budget_text(budget: Mapping[str, Any] | None) -> str:
    """One line naming a campaign budget (episodes, episode length, evaluation)."""
    if budget is None:
        return "no finished runs"
    duration = budget.get("env_kwargs", {}).get("duration_s", 180.0)
    return (
        f"budget '{budget['name']}': {budget['episodes']} training episodes of {duration:g} s, an evaluation "
        f"every {budget['eval_every']} episodes on the {budget['n_eval_episodes']} fixed evaluation episodes"
    )


def _seed_text(counts: Mapping[str, int]) -> str:
    present = [f"{SPECS[k].label}: {n}" for k, n in counts.items() if n]
    missing = [SPECS[k].label for k, n in counts.items() if not n]
    text = "seeds per variant: " + ("; ".join(present) if present else "none")
    return text + (f". Missing (no finished run): {', '.join(missing)}" if missing else "")


def scenario_text(key: str) -> str:
    """The scenario of a run key, in the paper's symbols."""
    kwargs = {**DEFAULT_SCENARIO, **SPECS[key].env_kwargs}
    return (
        f"U = {kwargs['n_uavs']} UAVs, K = {kwargs['n_users']} users, V_max = "
        f"{kwargs['max_user_speed_mps']:g} m/s, "
        f"P_max = {kwargs['max_tx_power_dbm']:g} dBm, {kwargs.get('channel', '3gpp')} channel, T = 180 s, "
        "T_r = 60 s"
    )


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


def _finish_axes(ax: Any, xlabel: str, ylabel: str, title: str, empty: bool) -> None:
    if empty:
        _no_data(ax, title)
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7.5, loc="best")


CURVE_Y = "evaluation throughput Σ_t R(t) (Mb)"
INTERVAL_FOOTER = f"line: mean over seeds; band: {stats.INTERVAL_METHOD}"


# ---------------------------------------------------------------------- F1
F1_KEYS = ("F1/sdqn", "F1/sdqn_oma", "F1/sdqn_lr0.01", "F1/sdqn_oma_lr0.01")


def figure_f1(results: Results, out: Path) -> FigureInfo:
    fig, ax = _figure()
    data, counts = _curves(ax, results, F1_KEYS)
    title = "F1: SDQN training, NOMA vs OMA, learning rates 1e-3 and 1e-2"
    _finish_axes(ax, "training episode", CURVE_Y, title, not any(counts.values()))
    budget = budget_text(results.budget())
    _save(fig, out / "F1.png", f"{budget}; {INTERVAL_FOOTER}")
    _write_csv(data, out / "F1.csv")
    caption = (
        "**F1.** Evaluation throughput (Σ_t R(t) of a test episode, mean over the fixed evaluation "
        "episodes) "
        f"vs training episode for SDQN with NOMA and with OMA (FDMA), at the paper's learning rates 1e-3 "
        f"and 1e-2 (same hyperparameters otherwise). Scenario: {scenario_text('F1/sdqn')}. {budget}. "
        f"{_seed_text(counts)}. Line: mean over training seeds; band: {stats.INTERVAL_METHOD}."
    )
    return FigureInfo("F1", title, caption, "F1.png", "F1.csv", counts)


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


def figure_f2(results: Results, out: Path) -> FigureInfo:
    runs = [r for r in results.get("F1/sdqn") if len(list(r.folder.glob("trajectory_ep*.csv"))) >= 2]
    fig, (plan, height) = _figure(ncols=2, width=11.0, height=5.0)
    title = "F2: trajectory of a UAV serving a 2-user cluster"
    counts = {"F1/sdqn": len(runs)}
    rows, extra = [], {}
    if runs:
        run = runs[0]
        files = sorted(
            run.folder.glob("trajectory_ep*.csv"), key=lambda p: float(p.stem[len("trajectory_ep") :])
        )
        tables = {float(p.stem[len("trajectory_ep") :]): pd.read_csv(p) for p in files[:2]}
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
    plan.set(xlabel="x (m)", ylabel="y (m)", title="(a) plan view (users dotted, × = at the end)")
    height.set(xlabel="t (s)", ylabel="altitude h (m)", title="(b) altitude profile", ylim=(20, 150))
    for ax in (plan, height):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    budget = results.budget()
    _save(
        fig,
        out / "F2.png",
        f"{budget_text(budget)}; training seed {extra.get('seed', 'n/a')}, evaluation episode 1",
    )
    columns = ["checkpoint_episode", "t_s", "kind", "index", "x_m", "y_m", "z_m", "serving"]
    data = pd.concat(rows, ignore_index=True)[columns] if rows else pd.DataFrame(columns=columns)
    _write_csv(data, out / "F2.csv")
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
        what, models = "no run with both trajectory files", "n/a"
    caption = (
        "**F2.** Plan view (a) and altitude profile (b) in the first evaluation episode (seed 10000) of "
        f"{what}, "
        f"flown by {models} (the paper's 100 and 250 of 300, scaled to the budget). Scenario: "
        f"{scenario_text('F1/sdqn')}. {budget_text(budget)}. One seed (a trajectory, not a statistic)."
    )
    return FigureInfo("F2", title, caption, "F2.png", "F2.csv", counts, extra)


# ---------------------------------------------------------------------- F3
F3_KEYS = ("F1/sdqn", "F3/sdqn_norecluster", "F3/mutual")


def trace_stats(runs: Sequence[RunData]) -> pd.DataFrame:
    """Sum rate per time step: per seed the mean over evaluation episodes, then mean and CI over seeds."""
    traces = [t for r in runs if (t := r.table("trace.csv")) is not None]
    if not traces:
        return pd.DataFrame(columns=["t_s", "n_seeds", "mean", "ci_low", "ci_high"])
    per_seed_rate = np.stack([t.drop(columns="t_s").to_numpy().mean(axis=1) for t in traces])  # [seeds, T]
    rows = []
    for i, t in enumerate(traces[0]["t_s"]):
        est = stats.mean_ci(per_seed_rate[:, i])
        rows.append([float(t), est.n, est.value, est.low, est.high])
    return pd.DataFrame(rows, columns=["t_s", "n_seeds", "mean", "ci_low", "ci_high"])


def figure_f3(results: Results, out: Path) -> FigureInfo:
    fig, ax = _figure()
    data, counts = _curves(ax, results, F3_KEYS, trace_stats, x="t_s")
    t_end = float(data["t_s"].max()) if len(data) else 0.0
    for t in (RECLUSTER_S, 2 * RECLUSTER_S):
        if t <= t_end:  # re-clustering instants inside the episode
            ax.axvline(t, color="0.5", lw=0.8, ls="--")
    title = "F3: sum rate in a test episode, with and without re-clustering"
    _finish_axes(ax, "t (s)", "sum rate R(t) (kb/s)", title, not any(counts.values()))
    budget = budget_text(results.budget())
    _save(fig, out / "F3.png", f"final models; {budget}; {INTERVAL_FOOTER}")
    _write_csv(data, out / "F3.csv")
    caption = (
        "**F3.** Sum rate R(t) per time step of the final models (end of training) in the test episodes: "
        "SDQN with "
        "re-clustering every 60 s (vertical dashed lines: t = 60 and 120 s), SDQN with the t = 0 clusters "
        "kept, and mutual learning "
        f"(shared DQN, equal clusters of K/U = 2). Per seed, R(t) is averaged over the fixed evaluation "
        f"episodes. Scenario: {scenario_text('F1/sdqn')}. {budget}. {_seed_text(counts)}. Line: mean over "
        f"training seeds; band: {stats.INTERVAL_METHOD}."
    )
    return FigureInfo("F3", title, caption, "F3.png", "F3.csv", counts)


# ---------------------------------------------------------------------- F4
F4Point = tuple[int, int, float, float]
"""(U, K, V_max in m/s, P_max in dBm)."""


def _f4_power_means(by_sample: Mapping[float, Mapping[int, float]]) -> np.ndarray:
    """Per sample, the mean over speeds; only samples present at every speed (else the means mix speeds)."""
    common = set.intersection(*(set(v) for v in by_sample.values())) if by_sample else set()
    return np.array([np.mean([v[s] for v in by_sample.values()]) for s in sorted(common)], dtype=float)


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
            high = _f4_power_means({v: at(v, high_p) for v in F4_SPEEDS_MPS})
            low = _f4_power_means({v: at(v, low_p) for v in F4_SPEEDS_MPS})
            if high.size and low.size:
                change = stats.ratio_ci(high, low)
                terms.append(f"P_max {high_p:g} vs {low_p:g} dBm: {stats.format_ci(change, True)}")
        if terms:
            parts.append(f"(U, K) = ({n_uavs}, {n_users}): " + ", ".join(terms))
    return "; ".join(parts)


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
                samples, over = reference_samples(runs) if policy == "greedy" else seed_samples(runs)
                values[policy][(n_uavs, n_users, speed, power)] = samples
                est = stats.mean_ci(list(samples.values()))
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
    data = pd.DataFrame(rows, columns=[*COLUMNS["F4"], "variant"])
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
F5_LEARNED = ("F5/dqn", "F5/sdqn2d", "F3/mutual", "F5/sdqn_nomask", "F1/sdqn", "F5/maskppo")
F5_REFERENCES = ("F5/circular", "F5/greedy", "F5/random")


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
            color="0.3" if key != "F5/greedy" else "k",
        )
        frames.append(table.assign(variant=key, label=SPECS[key].label, interval_over=over))
    return frames


def _schemes_figure(
    results: Results, out: Path, name: str, title: str, learned: Sequence[str], references: Sequence[str]
) -> tuple[dict[str, int], str]:
    """Learning curves of ``learned`` with ``references`` as horizontal lines: ``<name>.png`` and ``.csv``.

    :return: seeds per run key, and the budget's text.
    """
    fig, ax = _figure(width=8.5, height=5.2)
    data, counts = _curves(ax, results, learned)
    x_max = max([float(data["episode"].max())] if len(data) else [1.0])
    frames = [data, *_reference_lines(ax, results, references, x_max, counts)]
    _finish_axes(ax, "training episode", CURVE_Y, title, not any(counts.values()))
    budget = budget_text(results.budget())
    _save(fig, out / f"{name}.png", f"{budget}; {INTERVAL_FOOTER}; references: horizontal lines")
    _write_csv(pd.concat(frames, ignore_index=True), out / f"{name}.csv")
    return counts, budget


def figure_f5(results: Results, out: Path) -> FigureInfo:
    title = "F5: trajectory / learning schemes"
    counts, budget = _schemes_figure(results, out, "F5", title, F5_LEARNED, F5_REFERENCES)
    caption = (
        "**F5.** Evaluation throughput vs training episode of the learning schemes: independent DQN (one "
        "network "
        "and buffer per UAV, same compute), SDQN-2D (fixed 100 m altitude), mutual learning (equal "
        "clusters), "
        "SDQN-3D without masking (invalid actions penalized), SDQN-3D, and sb3-contrib MaskablePPO on the "
        "same "
        f"env and budget; horizontal lines: the scripted references circular (100 m round the cluster "
        "centroid), greedy (one-step look-ahead on the mean channel, the model-based reference) and random "
        "valid "
        f"actions, evaluated on the same episodes. Scenario: {scenario_text('F1/sdqn')}. {budget}. "
        f"{_seed_text(counts)}. Learned: mean over training seeds, band {stats.INTERVAL_METHOD}; "
        "deterministic "
        f"references (one run): band = 95 % bootstrap CI over the evaluation episodes."
    )
    return FigureInfo("F5", title, caption, "F5.png", "F5.csv", counts)


# ---------------------------------------------------------------------- F7 (beyond the paper: SDQN+)
F7_LEARNED = ("F1/sdqn", "F5/maskppo", "F7/sdqn_plus", "F7/sdqn_plus_mean_rate")
F7_REFERENCES = ("F5/circular", "F5/random", "F5/greedy")
F7_ABLATIONS = tuple(s.key for s in RUNS if s.figure == "F7" and s.key != "F7/sdqn_plus")
LADDER_GREEDY = {"L0": "L/greedy_one_map_no_fading", "L1": "L/greedy_one_map", "L2": "L/greedy_one_map",
                 "L3": "F5/greedy"}  # fmt: skip
"""The greedy reference on each rung's env (γ does not change a one-step look-ahead)."""


def _share_row(key: str, runs: Sequence[RunData], greedy: Sequence[RunData]) -> dict[str, Any]:
    """Final throughput (mean, CI over seeds) and its share of greedy's (ratio CI), one table row."""
    final = stats.mean_ci(per_seed(runs, final_throughput)) if runs else None
    share = None
    if runs and greedy:
        samples, _ = reference_samples(greedy)
        share = stats.ratio_ci(per_seed(runs, final_throughput), list(samples.values()))
    return {
        "variant": key,
        "label": SPECS[key].label,
        "n_seeds": len(runs),
        "final_mb": final.value if final else np.nan,
        "final_ci_low": final.low if final else np.nan,
        "final_ci_high": final.high if final else np.nan,
        "share_of_greedy": share.value + 1 if share else np.nan,
        "share_ci_low": share.low + 1 if share else np.nan,
        "share_ci_high": share.high + 1 if share else np.nan,
    }


def ablation_table(results: Results) -> pd.DataFrame:
    """SDQN+, the paper's SDQN and SDQN+ with one ingredient removed: final throughput and share of greedy."""
    greedy = results.get("F5/greedy")
    keys = ("F7/sdqn_plus", *F7_ABLATIONS, "F1/sdqn")
    return pd.DataFrame([_share_row(k, results.get(k), greedy) for k in keys])


def ladder_table(results: Results) -> pd.DataFrame:
    """SDQN+ on each rung of the ladder (MODEL.md §14.2) beside greedy on the same env."""
    rows = []
    for rung, greedy_key in LADDER_GREEDY.items():
        key = "F7/sdqn_plus" if rung == "L3" else f"L/sdqn_plus_{rung}"  # L3: the default scenario
        greedy = results.get(greedy_key)
        row = _share_row(key, results.get(key), greedy)
        row["greedy_mb"] = reference_estimate(greedy)[0].value if greedy else np.nan
        rows.append({"rung": rung, **row})
    return pd.DataFrame(rows)


def figure_f7(results: Results, out: Path) -> FigureInfo:
    title = "F7: SDQN+ (beyond the paper)"
    counts, budget = _schemes_figure(results, out, "F7", title, F7_LEARNED, F7_REFERENCES)
    ablation = ablation_table(results)
    _write_csv(ablation, out / "F7_ablation.csv")
    ladder = ladder_table(results)
    _write_csv(ladder, out / "ladder.csv")
    for key in (*F7_ABLATIONS, *(f"L/sdqn_plus_{r}" for r in LADDER_GREEDY if r != "L3")):
        counts[key] = len(results.get(key))
    caption = (
        "**F7.** Evaluation throughput vs training episode of SDQN+ (zoo_configs/sdqn_plus.yml: "
        "own-turn bootstrapping, a branching dueling head, users' offsets at 1 per 50 m, cluster size and "
        "time-to-go in the state, action-mean potential shaping, Double DQN, Huber loss; MODEL.md §14), "
        "SDQN+ with the mean-rate potential instead, the paper's SDQN and MaskablePPO; horizontal "
        "lines: circular, random and greedy on the same episodes. Scenario: "
        f"{scenario_text('F1/sdqn')}. {budget}. {_seed_text({k: counts[k] for k in F7_LEARNED})}. Learned: "
        f"mean over training seeds, band {stats.INTERVAL_METHOD}; references: 95 % bootstrap CI over the "
        "evaluation episodes."
    )
    extra = {"ablation": ablation.to_dict("records"), "ladder": ladder.to_dict("records")}
    return FigureInfo("F7", title, caption, "F7.png", "F7.csv", counts, extra)


# ---------------------------------------------------------------------- F6
def _outage_table(outage: pd.DataFrame | None) -> pd.DataFrame:
    rows = []
    groups = [] if outage is None else outage.groupby(["access", "split_ratio", "cluster_size"])
    for (access, rho, n), group in groups:
        values = group["worst_user_outage"].to_numpy()
        est = stats.mean_ci(values)
        rows.append([access, rho, n, len(values), est.value, values.min(), values.max(), est.low, est.high])
    columns = ["access", "split_ratio", "cluster_size", "n_draws", "mean_outage", "min_outage", "max_outage"]
    return pd.DataFrame(rows, columns=[*columns, "ci_low", "ci_high"])


def figure_f6(results: Results, out: Path) -> FigureInfo:
    runs = results.get("F6/outage")
    fig, ax = _figure()
    table = _outage_table(runs[0].table("outage.csv") if runs else None)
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
    return FigureInfo("F6", title, caption, "F6.png", "F6.csv", {"F6/outage": len(runs)})


# ---------------------------------------------------------------------- T1: the claims
@dataclass(frozen=True)
class Claim:
    """One row of T1 (MODEL.md §11).

    :param kind: ``"ratio"`` (relative difference of per-seed means, a vs b), ``"equivalence"`` (no change),
        ``"at_most"`` (a quantity bounded by ``bound``) or ``"slope"`` (F6's outage trend).
    :param metric: per-seed number: ``final``, ``convergence``, ``first_interval``, ``train_wall``, ``early``.
    :param sign: the paper's direction (+1: a above b).
    """

    id: str
    claim: str
    paper: str
    paper_value: float | None
    kind: str
    metric: str = "final"
    a: str = ""
    b: str = ""
    sign: int = 1
    bound: float | None = None
    source: str = ""
    sensitivity: bool = False


CLAIMS: tuple[Claim, ...] = (
    Claim("C1", "SDQN vs independent DQN: throughput", "+20 %", 0.20, "ratio", "final", "F1/sdqn", "F5/dqn",
          source="F5"),
    Claim("C2", "SDQN vs independent DQN: training time (episodes to converge)", "−10 %", -0.10, "ratio",
          "convergence", "F1/sdqn", "F5/dqn", sign=-1, source="F5"),
    Claim("C3", "SDQN vs independent DQN: training time (wall clock per run)", "−10 %", -0.10, "ratio",
          "train_wall", "F1/sdqn", "F5/dqn", sign=-1, source="meta"),
    Claim("C4", "SDQN vs mutual learning: throughput", "+9 %", 0.09, "ratio", "final", "F1/sdqn", "F3/mutual",
          source="F5"),
    Claim("C5", "mutual vs SDQN: sum rate in the first clustering interval (t < 60 s)", "+10 %", 0.10,
          "ratio",
          "first_interval", "F3/mutual", "F1/sdqn", source="F3"),
    Claim("C6", "SDQN vs mutual: episodes to converge (SDQN 26 % slower)", "+26 %", 0.26, "ratio",
          "convergence", "F1/sdqn", "F3/mutual", source="F5"),
    Claim("C7", "NOMA vs OMA, lr 1e-3: throughput", "+13 %", 0.13, "ratio", "final", "F1/sdqn", "F1/sdqn_oma",
          source="F1"),
    Claim("C8", "NOMA vs OMA, lr 1e-2: throughput", "> 0", None, "ratio", "final", "F1/sdqn_lr0.01",
          "F1/sdqn_oma_lr0.01", source="F1"),
    Claim("C9", "dynamic re-clustering vs none: throughput", "+27 %", 0.27, "ratio", "final", "F1/sdqn",
          "F3/sdqn_norecluster", source="F3"),
    Claim("C10", "no learning in the first ~50 episodes (SDQN, episode 50 vs the first evaluation)", "≈ 0",
          0.0,
          "equivalence", "early", "F1/sdqn", source="F1"),
    Claim("C11", "SDQN converged by ~250 episodes (episodes to converge)", "≤ 250", 250.0, "at_most",
          "convergence", "F1/sdqn", bound=250.0, source="F1"),
    Claim("C12", "worst-user outage grows with NOMA cluster size (slope, ρ = 0.5)", "> 0", None, "slope",
          source="F6"),
    Claim("S1", "sensitivity, channel='paper': NOMA vs OMA, lr 1e-3", "+13 %", 0.13, "ratio", "final",
          "T1/sdqn_channel_paper", "T1/sdqn_oma_channel_paper", source="T1", sensitivity=True),
)  # fmt: skip


def _scale(episodes: float, budget: Mapping[str, Any] | None) -> float:
    """An episode count of the paper's 300-episode schedule, scaled to the campaign's budget."""
    return episodes * (budget["episodes"] if budget else PAPER_EPISODES) / PAPER_EPISODES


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


def _early_ratio(runs: Sequence[RunData], budget: Mapping[str, Any] | None) -> stats.Estimate:
    """Per seed: throughput at episode 50 (scaled) vs at the first evaluation point; paired by seed."""
    at_50 = per_seed(runs, lambda r: throughput_at(r, _scale(50, budget)))
    first = per_seed(runs, first_throughput)
    return stats.statistic_ci((at_50, first), _ratio_of_means, paired=True)


def _ratio_of_means(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(a, axis=axis) / np.mean(b, axis=axis) - 1.0


def _slope(*outages: np.ndarray, axis: int = -1) -> np.ndarray:
    """Least-squares slope of the mean outage over cluster sizes 1..n (per unit of n)."""
    means = np.stack([np.mean(o, axis=axis) for o in outages], axis=-1)  # [..., sizes]
    n = np.arange(1, len(outages) + 1, dtype=float)
    centred = n - n.mean()
    return (means * centred).sum(axis=-1) / (centred**2).sum()


def _outage_slope(results: Results) -> stats.Estimate | None:
    runs = results.get("F6/outage")
    if not runs:
        return None
    outage = runs[0].table("outage.csv")
    chosen = outage[(outage["access"] == "noma") & (outage["split_ratio"] == 0.5)]
    samples = [
        g.sort_values("draw")["worst_user_outage"].to_numpy() for _, g in chosen.groupby("cluster_size")
    ]
    return stats.statistic_ci(samples, _slope, paired=True)  # the same draws across sizes


def evaluate_claim(claim: Claim, results: Results) -> dict[str, Any]:
    """Measure one claim: value, CI, verdict, and whether the paper's value lies in the CI."""
    budget = results.budget()
    row: dict[str, Any] = {"id": claim.id, "claim": claim.claim, "paper": claim.paper, "source": claim.source}
    a_runs, b_runs = results.get(claim.a), results.get(claim.b)
    row.update(n_a=len(a_runs), n_b=len(b_runs), a=claim.a, b=claim.b)
    est: stats.Estimate | None = None
    bound = None if claim.bound is None else _scale(claim.bound, budget)
    if claim.kind == "ratio" and a_runs and b_runs:
        metric = _metric(claim.metric, budget)
        est = stats.ratio_ci(per_seed(a_runs, metric), per_seed(b_runs, metric))
        verdict = stats.verdict_direction(est, claim.sign)
    elif claim.kind == "equivalence" and a_runs:
        est = _early_ratio(a_runs, budget)
        verdict = stats.verdict_equivalence(est, EQUIVALENCE_MARGIN)
    elif claim.kind == "at_most" and a_runs:
        est = stats.mean_ci(per_seed(a_runs, convergence_episode))
        verdict = stats.verdict_at_most(est, bound)
    elif claim.kind == "slope" and (est := _outage_slope(results)) is not None:
        row.update(n_a=est.n, a="F6/outage")
        verdict = stats.verdict_direction(est, claim.sign)
    else:
        verdict = stats.INCONCLUSIVE
    compared = [runs for runs in (a_runs, b_runs) if runs]
    if est is not None and claim.metric == "convergence" and not all(map(learned, compared)):
        # "Episodes to converge" times the rise to a curve's own final level: with no measurable rise it
        # times noise, and a verdict on it would say nothing about learning speed.
        verdict = stats.INCONCLUSIVE
        row["note"] = "no measurable learning"
    percent = claim.kind in ("ratio", "equivalence")
    row.update(
        unit="relative" if percent else ("episodes" if claim.kind == "at_most" else "outage per user"),
        measured=np.nan if est is None else est.value,
        ci_low=np.nan if est is None else est.low,
        ci_high=np.nan if est is None else est.high,
        measured_text="no runs"
        if est is None
        else stats.format_ci(est, percent=percent, digits=1 if percent else 3)
        + (f" ({row['note']})" if "note" in row else ""),
        verdict=verdict,
        bound=bound,
    )
    expected = bound if claim.kind == "at_most" else claim.paper_value
    inside = (
        None if est is None or expected is None or claim.kind != "ratio" else stats.contains(est, expected)
    )
    row["paper_in_ci"] = {None: "n/a", True: "yes", False: "no"}[inside]
    return row


def table_t1(results: Results, out: Path) -> FigureInfo:
    rows = [evaluate_claim(c, results) for c in CLAIMS]
    table = pd.DataFrame(rows)
    _write_csv(table, out / "T1.csv")
    lines = [
        "| id | claim | paper | measured [95 % CI] | verdict | paper value in CI | seeds (a, b) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        seeds = f"{r['n_a']}, {r['n_b']}" if r["b"] else f"{r['n_a']}"
        lines.append(
            f"| {r['id']} | {r['claim']} | {r['paper']} | {r['measured_text']} | **{r['verdict']}** | "
            f"{r['paper_in_ci']} | {seeds} |"
        )
    (out / "T1.md").write_text("\n".join(lines) + "\n")
    counts = {k: len(results.get(k)) for c in CLAIMS for k in (c.a, c.b) if k}
    caption = (
        f"**T1.** The paper's claims (MODEL.md §11) against this campaign. Ratios are mean(a)/mean(b) − 1 "
        f"over training seeds of per-seed values; {stats.INTERVAL_METHOD}, the groups resampled "
        f"independently (C10: paired by seed; C12: paired over the Monte-Carlo draws). "
        f"{budget_text(results.budget())}."
    )
    return FigureInfo("T1", "T1: claims", caption, "T1.md", "T1.csv", counts, {"rows": rows})


# ---------------------------------------------------------------------- entry point
FIGURE_FUNCTIONS: dict[str, Callable[[Results, Path], FigureInfo]] = {
    "F1": figure_f1,
    "F2": figure_f2,
    "F3": figure_f3,
    "F4": figure_f4,
    "F5": figure_f5,
    "F6": figure_f6,
    "F7": figure_f7,
    "T1": table_t1,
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
