"""``docs/RESULTS.md``: the results report, generated from the results and the figures' summary.

Every number in the report is read from ``results/`` (run metadata, evaluation files, the campaign log,
:mod:`experiments.results`), measured by :mod:`experiments.metrics`, or taken from what
:mod:`experiments.figures` computed; nothing measured is written here by hand, and nothing is computed
here: this module only writes Markdown.

Its first paragraph says which claims hold in which regime (MODEL.md §13) and why the regimes can differ;
a regime whose runs have not finished is reported as not run yet, with the command that runs it, never
with a verdict.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments import metrics, stats
from experiments.evaluation import EVAL_SEEDS
from experiments.launch import train_command
from experiments.metrics import (
    CONVERGENCE_LEVEL,
    CONVERGENCE_WINDOW,
    EQUIVALENCE_MARGIN,
    NOT_RUN,
    final_estimate,
    first_interval_sizes,
    learning_gain,
    reference_estimate,
)
from experiments.registry import (
    DEFAULT_SCENARIO,
    F5_LEARNED,
    F5_REFERENCES,
    FIGURE_RUNS,
    GENERALIZATION,
    GREEDY,
    GREEDY_NO_FADING,
    LADDER,
    LADDER_CONFIGS,
    PAPER_REGIME,
    REGIME_FIGURES,
    REGIME_TEXT,
    REGIMES,
    REQUIRED_RUNS,
    REQUIRED_SEEDS,
    ROOT,
    SDQN,
    SDQN_BANDIT,
    SDQN_NO_FADING,
    SDQN_PLUS,
    SDQN_USER_OFFSETS,
    SPECS,
    budget_text,
    figure_id,
    in_regime,
    regime_start_m,
    split_key,
)
from experiments.results import SPEC, FigureInfo, Results, RunData, read_campaign_log, read_rows, read_spec


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.2f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


def campaign_command(
    budget: Mapping[str, Any] | None, seeds: int, f4_seeds: int, only: str | None = None
) -> str:
    """The command that (re)makes this report's results with this budget."""
    if budget is None:
        flags = "--budget paper"
    elif budget["name"] in ("paper", "smoke"):
        flags = f"--budget {budget['name']}"
    else:
        flags = f"--episodes {budget['episodes']}"
    only_flag = f" --only {only}" if only else ""
    return f"python -m experiments {flags} --seeds {seeds} --f4-seeds {f4_seeds} -j 2{only_flag}"


PAPER_REGIME_ITEMS = (*(figure_id(f, PAPER_REGIME) for f in REGIME_FIGURES), figure_id("F7", PAPER_REGIME))
"""The report's items in the paper regime: F1_paper, F2_paper, F3_paper, F5_paper, T1_paper and SDQN+'s
F7_paper."""


def paper_regime_command(
    budget: Mapping[str, Any] | None, seeds: int, items: Sequence[str] = PAPER_REGIME_ITEMS
) -> str:
    """The campaign that runs (or completes) every run of the paper regime (or of ``items``), and nothing
    else."""
    flags = campaign_command(budget, seeds, 0).split(" --seeds")[0].removeprefix("python -m experiments ")
    return f"python -m experiments.campaign {flags} --only {','.join(items)} --seeds {seeds} -j 2"


def docs_command(budget: Mapping[str, Any] | None, seeds: int, f4_seeds: int) -> str:
    """The command that rewrites this report from the results there are (no training)."""
    flags = campaign_command(budget, seeds, f4_seeds).removeprefix("python -m experiments ")
    return f"python -m experiments --no-campaign {flags.removesuffix(' -j 2')} --docs docs"


# ---------------------------------------------------------------------- the regimes (MODEL.md §13)
def _runs_done(results: Results, items: tuple[str, ...], seeds: int) -> tuple[int, int]:
    """Finished runs of ``items`` (each run once, at most ``seeds`` seeds per key), and how many there are."""
    keys = list(dict.fromkeys(k for item in items for k in FIGURE_RUNS[item]))
    return sum(min(len(results.get(k)), seeds) for k in keys), len(keys) * seeds


def _verdict_groups(rows: list[Mapping[str, Any]]) -> str:
    """``holds: C7, C9; does not hold: C1; …`` of one regime's T1 rows (groups without a claim left out)."""
    order = (stats.HOLDS, stats.DOES_NOT_HOLD, stats.INCONCLUSIVE, NOT_RUN)
    groups = {v: [r["id"] for r in rows if r["verdict"] == v] for v in order}
    return "; ".join(
        f"{'**' + v + '**' if v != NOT_RUN else v}: {', '.join(ids)}" for v, ids in groups.items() if ids
    )


def _scheme(infos: Mapping[str, FigureInfo], key: str, regime: str) -> Mapping[str, Any] | None:
    """The row of ``key`` (a generalization-regime key) in ``regime`` of the side-by-side table."""
    if "regimes" not in infos:
        return None
    rows = infos["regimes"].extra["rows"]
    return next((r for r in rows if r["variant"] == key and r["regime"] == regime and r["n_seeds"]), None)


def _ci_text(row: Mapping[str, Any] | None, name: str, share: bool) -> str:
    """One estimate of a side-by-side row as text: a share (``25.1 % [20.4, 31.0]``) or a relative change.

    Shares keep one decimal: paired by seed, a share's interval can be narrower than one percent.
    """
    if row is None or not row["n_seeds"] or not np.isfinite(row[name]):
        return NOT_RUN
    value, low, high = row[name], row[f"{name}_ci_low"], row[f"{name}_ci_high"]
    if share:
        return f"{100 * value:.1f} %" + (f" [{100 * low:.1f}, {100 * high:.1f}]" if np.isfinite(low) else "")
    return stats.format_ci(stats.Estimate(value, low, high, int(row["n_seeds"])), percent=True)


def _paper_regime_status(
    paper_rows: list[Mapping[str, Any]], done: int, total: int, commands: tuple[str, str]
) -> tuple[str, list[Mapping[str, Any]]]:
    """What the paper regime's T1 says, and its rows with a verdict (C12, without a scenario, left out)."""
    ran = [r for r in paper_rows if r["verdict"] != NOT_RUN and r["id"] != "C12"]
    campaign, docs = commands
    if not ran:
        text = (
            f"**not run yet** ({done} of {total} runs finished), so no verdict is given for it; "
            f"`{campaign}` runs them, then `{docs}` rewrites this report"
        )
        return text, ran
    text = _verdict_groups(paper_rows)
    if done < total:
        text += f"; {total - done} of its {total} runs are not finished yet (`{campaign}`)"
    return text, ran


def regime_differences(
    paper_rows: list[Mapping[str, Any]], general_rows: list[Mapping[str, Any]]
) -> tuple[list[str], list[str]]:
    """The claims whose verdicts differ between the regimes, and those not compared yet.

    Why the second list: with one seed a claim's interval cannot be estimated, so its verdict is
    "inconclusive" by construction; against a verdict of the other regime that is no difference.
    """
    other = {r["id"]: r["verdict"] for r in general_rows}
    differ, few = [], []
    for row in paper_rows:
        seeds = [int(row["n_a"])] + ([int(row["n_b"])] if row.get("b") else [])  # a one-arm claim: n_a
        if any(n < 2 for n in seeds):
            few.append(row["id"])
        elif row["verdict"] != other.get(row["id"]):
            verdicts = f"paper regime: {row['verdict']}; generalization: {other.get(row['id'], NOT_RUN)}"
            differ.append(f"{row['id']} ({verdicts})")
    return differ, few


def sizes_text(counts: Mapping[tuple[int, ...], int]) -> str:
    """``(2, 2, 2) on 5 of 5 seeds`` (most frequent first), or not run yet without a trajectory."""
    if not counts:
        return NOT_RUN
    total = sum(counts.values())
    parts = [f"({', '.join(map(str, k))}) on {n}" for k, n in sorted(counts.items(), key=lambda kv: -kv[1])]
    return f"{', '.join(parts)} of {total} seeds"


def paired_readings(rows: list[Mapping[str, Any]]) -> str:
    """``C4 (a above b in 4 of 5 pairs) and C7 (…) would read holds``: the T1 rows whose paired reading
    is not their verdict, grouped by reading ("" when none)."""
    changed: dict[str, list[str]] = {}
    for row in rows:
        reading = row.get("paired_reading", "n/a")
        if reading not in ("n/a", row["verdict"]):
            above = f"{row['paired_a_above']} of {row['n_paired']} pairs"
            changed.setdefault(reading, []).append(f"{row['id']} (a above b in {above})")
    return "; ".join(
        f"{', '.join(ids[:-1]) + ' and ' if len(ids) > 1 else ''}{ids[-1]} would read {reading}"
        for reading, ids in changed.items()
    )


def _regimes_paragraph(
    infos: Mapping[str, FigureInfo],
    results: Results,
    budget: Mapping[str, Any] | None,
    seeds: int,
    f4: int,
    docs_dir: Path | None = None,
) -> list[str]:
    """The report's first paragraph: which claims hold in which regime, and why the regimes can differ."""
    rows = {r: infos[figure_id("T1", r)].extra["rows"] for r in REGIMES if figure_id("T1", r) in infos}
    done, total = _runs_done(results, PAPER_REGIME_ITEMS, seeds)
    commands = paper_regime_command(budget, seeds), docs_command(budget, seeds, f4)
    paper, ran = _paper_regime_status(rows.get(PAPER_REGIME, []), done, total, commands)
    general_rows = rows.get(GENERALIZATION, [])
    lines = [
        "**Which claims hold in which regime (MODEL.md §13).** T1's primary rows are in the *paper "
        f"regime*, the authors' set-up: {REGIME_TEXT[PAPER_REGIME]}. The *generalization regime* keeps its "
        f"rows beside them: {REGIME_TEXT[GENERALIZATION]}. Paper regime: {paper}. Generalization regime: "
        f"{_verdict_groups(general_rows)}. C12 (F6) is a simulation without a scenario, the same in both."
    ]
    if paired := paired_readings(ran):
        lines.append(
            f"Read paired by seed instead (T1's last column: supplementary, a reading chosen after the "
            f"runs were seen; seed s of both variants plays one scenario), the paper regime's {paired}."
        )
    if ran:
        differ, few = regime_differences(ran, general_rows)
        if differ:
            lines.append(f"The regimes differ on {', '.join(differ)}.")
        elif len(few) < len(ran):
            lines.append("The regimes agree on every claim compared in both.")
        if few:
            lines.append(f"Not compared yet (fewer than 2 seeds in the paper regime): {', '.join(few)}.")
    sizes = {r: sizes_text(first_interval_sizes(results.get(in_regime(SDQN, r)))) for r in REGIMES}
    lines.append(
        "Measured first interval (cluster sizes at t = 0 of F2's evaluation episode, one per training "
        f"seed of SDQN): paper regime {sizes[PAPER_REGIME]}; generalization regime "
        f"{sizes[GENERALIZATION]}."
    )
    gain = {r: _ci_text(_scheme(infos, SDQN, r), "learning_gain", share=False) for r in REGIMES}
    share = {r: _ci_text(_scheme(infos, SDQN, r), "share_of_greedy", share=True) for r in REGIMES}
    starts_differ = regime_start_m(PAPER_REGIME) != regime_start_m(GENERALIZATION)
    differ_in = (
        "in the scenario, and in where users start (the paper regime's three pairs against the "
        "generalization regime's users on the CCC)"
        if starts_differ
        else "in the scenario alone (users start in the paper's three pairs in both)"
    )
    lines.append(
        f"Why they can differ: the regimes differ {differ_in}. In one fixed "
        "scenario a network can tie good actions to its own position and the CSI, memorizing where its "
        "users drive; across unseen maps the state of eq. 22, which holds no user geometry, cannot tell "
        "it where they go. "
        "Measured, SDQN's final throughput vs its untrained network (paired by seed): paper regime "
        f"{gain[PAPER_REGIME]}, generalization regime {gain[GENERALIZATION]}; its share of greedy's "
        f"throughput in the same regime: {share[PAPER_REGIME]} and {share[GENERALIZATION]} (the table "
        '"The regimes side by side" below T1).'
    )
    lines += _start_effect_lines(docs_dir, starts_differ)
    return [" ".join(lines), ""]


GREEDY_POLICY = "greedy"
"""The scripted policy the start-effect rows take shares of."""


def _start_effect_lines(docs_dir: Path | None, starts_differ: bool = True) -> list[str]:
    """What the users' start alone does (``python -m experiments.ablation --start-effect``): a share of the
    regimes' difference while their starts differ, else why runs made before the default changed differ."""
    rows = None if docs_dir is None else _diagnostic_rows(docs_dir, "start_effect.csv")
    if not rows:
        return []
    changes = [
        f"{r['policy']} "
        + stats.format_ci(
            stats.Estimate(float(r["change"]), float(r["ci_low"]), float(r["ci_high"]), int(r["n_episodes"])),
            percent=True,
        )
        for r in rows
    ]
    greedy = next((r for r in rows if r["policy"] == GREEDY_POLICY), None)
    shares = [
        f"{r['policy']}'s share {100 * float(r['ccc_mb']) / float(greedy['ccc_mb']):.1f} → "
        f"{100 * float(r['pairs_mb']) / float(greedy['pairs_mb']):.1f} %"
        for r in rows
        if greedy is not None and r is not greedy
    ]
    since = "" if starts_differ else " (the default since 2026-12-22)"
    comparable = "across the regimes" if starts_differ else "between runs with users on the CCC and in pairs"
    share_text = (
        f", and a share of greedy moves with the start too: {', '.join(shares)} (on the CCC → in pairs)"
        if shares
        else ""
    )
    return [
        "The start alone, on the generalization regime's evaluation episodes with users in the paper's "
        f"pairs{since} instead of on the CCC (scripted references, paired by episode; `python -m "
        "experiments.ablation --start-effect`, data [`figures/start_effect.csv`](figures/start_effect.csv)): "
        f"{', '.join(changes)}. So throughputs in Mb are not comparable {comparable}{share_text}."
    ]


def _regimes_table(infos: Mapping[str, FigureInfo]) -> list[str]:
    """F5's schemes in both regimes (the side-by-side table)."""
    info = infos.get("regimes")
    if info is None:
        return []
    lines = [
        f"### {info.title}",
        "",
        info.caption,
        "",
        "| scheme | regime | seeds | final throughput (Mb) [95 % CI] | share of greedy [95 % CI] | "
        "final vs untrained [95 % CI] |",
        "|---|---|---|---|---|---|",
    ]
    for row in info.extra["rows"]:
        final = NOT_RUN
        if row["n_seeds"]:
            n = int(row["n_seeds"])
            final = stats.format_ci(
                stats.Estimate(row["final_mb"], row["final_mb_ci_low"], row["final_mb_ci_high"], n), digits=2
            )
        share = "–" if row["variant"] == GREEDY else _ci_text(row, "share_of_greedy", share=True)
        learned = SPECS[row["variant"]].kind == "train"
        gain = _ci_text(row, "learning_gain", share=False) if learned else "–"
        lines.append(f"| {row['label']} | {row['regime']} | {row['n_seeds']} | {final} | {share} | {gain} |")
    return [*lines, "", f"Data: [`figures/{info.csv}`](figures/{info.csv}).", ""]


# ---------------------------------------------------------------------- campaign bookkeeping
def _campaign_log(results: Results) -> list[dict[str, Any]]:
    """The campaign invocations that ran at least one run.

    One that found every run finished (``make figures`` on a clone) did none of the campaign's work.
    """
    return [e for e in read_campaign_log(results.root) if e["done"] + e["failed"] > 0]


def _wall_section(results: Results) -> list[str]:
    log = _campaign_log(results)
    budget = results.budget()
    run_time = metrics.worker_seconds(results)
    lines = ["## The campaign", ""]
    if log:
        hosts = sorted({e["host"] for e in log})
        cores = sorted({str(e.get("cpu_count")) for e in log})
        jobs = sorted({str(e.get("jobs")) for e in log})
        lines.append(
            f"Wall time of the campaign here: **{_hours(metrics.busy_seconds(log))}** over {len(log)} "
            f"invocation(s) of the campaign runner, overlapping ones counted once, on {', '.join(hosts)} "
            f"({'/'.join(cores)} cores, "
            f"`-j {'/'.join(jobs)}`); the runs themselves took {_hours(run_time)} of worker time in total."
        )
    else:
        lines.append(f"No campaign log found; the runs took {_hours(run_time)} of worker time in total.")
    lines += ["", f"Budget: {budget_text(budget)}.", ""]
    by_algo = metrics.run_seconds_by_algo(results)
    if by_algo:
        lines += ["| ALGO | runs | median wall time per run (train + evaluation) |", "|---|---|---|"]
        for algo, (n, median) in by_algo.items():
            lines.append(f"| `{algo}` | {n} | {median:.0f} s |")
        lines.append("")
    return lines


_ITEMS = (
    *(
        item
        for f in ("F1", "F2", "F3", "F4", "F5", "F6", "T1")
        for item in (figure_id(f, PAPER_REGIME), f)
        if item in FIGURE_RUNS
    ),
    "D1",
    "F7",
    "L",
)
"""The report's items in order: each one of F1, F2, F3, F5 and T1 in the paper regime first, then in the
generalization regime."""


def _budget_section(results: Results, infos: Mapping[str, FigureInfo]) -> list[str]:
    budget = results.budget()
    paper = budget is not None and budget["name"] == "paper"
    lines = [
        "## What budget each figure got",
        "",
        "| item | variants with runs | seeds per variant | required (paper budget) | status |",
        "|---|---|---|---|---|",
    ]
    for name in _ITEMS:
        keys = list(dict.fromkeys(FIGURE_RUNS[name]))
        counts = [len(results.get(k)) for k in keys]
        present = [c for c in counts if c]
        # A deterministic reference (one run) meets any seed requirement by being there.
        by_key = {k: len(results.get(k)) for k in keys if SPECS[k].seeds != "one" and results.get(k)}
        seeded = list(by_key.values())
        required = set(REQUIRED_RUNS.get(name, keys))
        required_seeded = [c for k, c in by_key.items() if k in required]
        shown = seeded or present or [0]
        seeds = f"{min(shown)}–{max(shown)}" if min(shown) != max(shown) else str(max(shown))
        seeds += " (+ 1 run per deterministic reference)" if 0 < len(seeded) < len(present) else ""
        need = REQUIRED_SEEDS.get(name)
        enough = need is not None and all(c >= need for c in required_seeded)
        ok = paper and enough and len(present) == len(counts)
        if not present:
            status = "**not run yet**"
        elif name in ("F2", "F6", figure_id("F2", PAPER_REGIME)):
            status = "complete"
        elif ok and len(required_seeded) < len(seeded):
            fewer = sum(1 for k, c in by_key.items() if k not in required and c < need)
            status = "meets the requirement" + (
                f" (its required runs; {fewer} exploratory variant(s) with fewer seeds)" if fewer else ""
            )
        elif ok:
            status = "meets the requirement"
        else:
            short = (
                []
                if paper
                else [f"budget '{budget['name'] if budget else 'none'}', not the paper's 300 episodes"]
            )
            if need is not None and (not present or not enough):
                short.append(f"fewer than {need} seeds")
            if len(present) < len(counts):
                short.append(f"{len(counts) - len(present)} variant(s) missing")
            prefix = "**below the requirement**: " if need is not None or not paper else "**incomplete**: "
            status = prefix + "; ".join(short) if short else "complete"
        lines.append(f"| {name} | {len(present)} of {len(counts)} | {seeds} | {need or '–'} | {status} |")
    return [*lines, ""]


# ---------------------------------------------------------------------- where SDQN loses
def _diagnostic_rows(docs_dir: Path, name: str) -> list[dict[str, str]] | None:
    """The rows of ``<docs>/figures/<name>`` written by ``python -m experiments.ablation``; None if absent."""
    return read_rows(docs_dir / "figures" / name)


def _ablation_lines(docs_dir: Path) -> list[str]:
    """The greedy ablation (``python -m experiments.ablation``), when its CSV is there."""
    rows = _diagnostic_rows(docs_dir, "greedy_ablation.csv")
    if rows is None:
        return []
    table = [
        f"| {r['policy']} | {float(r['mean_mb']):.2f} "
        f"[{float(r['ci_low_mb']):.2f}, {float(r['ci_high_mb']):.2f}] |"
        for r in rows
    ]
    return [
        "What the greedy reference's throughput needs (`python -m experiments.ablation`: the greedy one-step "
        "look-ahead restricted to some actions, the 20 evaluation episodes, mean and 95 % bootstrap CI over "
        "episodes; data [`figures/greedy_ablation.csv`](figures/greedy_ablation.csv)):",
        "",
        "| policy | throughput (Mb) [95 % CI] |",
        "|---|---|",
        *table,
        "",
        "Most of it comes from moving towards the users: users drive at up to 10 m/s, a UAV flies 5 m per "
        "second, so one that does not keep heading for its users falls behind. Three things could stop a "
        "learner from finding those moves, each tested below: (1) the abstracted state of eq. 22 (own "
        "position, the other UAVs, sorted CSI) says how strong each link is but not where the users are; "
        "(2) one turn's reward may barely depend on the move next to its fading noise; (3) the Q-network "
        "may not resolve the small differences between the actions' values even without (1) and (2).",
        "",
    ]


def _snr_lines(docs_dir: Path) -> tuple[list[str], str | None]:
    """The reward's move signal vs its fading noise (``python -m experiments.ablation``); (lines, finding)."""
    rows = _diagnostic_rows(docs_dir, "reward_snr.csv")
    if rows is None:
        return [], None
    ratio, signal, noise = (metrics.column(rows, k) for k in ("ratio", "signal_bps", "noise_bps"))
    est = metrics.median_ci(ratio)
    samples = 2 * (1.96 / est.value) ** 2
    lines = [
        f"How much one turn's reward says about the move (same command, {len(rows)} turns of the greedy "
        "reference in the first evaluation episodes; data "
        "[`figures/reward_snr.csv`](figures/reward_snr.csv)): "
        f"on the mean channel the best move beats the median move by a median {np.median(signal) / 1e3:.2f} "
        f"kb/s of sum rate, while redrawing the Rayleigh fading (as every second does) spreads the sum rate "
        f"of one fixed action by a median std of {np.median(noise) / 1e3:.2f} kb/s: a signal-to-noise ratio "
        f"of {stats.format_ci(est, digits=3)} (median; 95 % bootstrap CI over the turns, taken as "
        "independent). Telling two moves "
        f"apart at that ratio from single turns takes about 2·(1.96/ratio)² ≈ {samples:,.0f} turns of the "
        "same state and moves; the whole budget is 162,000 turns over a continuous state and 217 actions.",
        "",
    ]
    return lines, f"one turn's reward tells the moves apart at a signal-to-noise ratio of {est.value:.3f}"


def _fading_test(results: Results) -> tuple[list[str], str | None]:
    """D1: SDQN trained and evaluated on the mean channel (no fading); (lines, finding or None)."""
    runs, greedy = results.get(SDQN_NO_FADING), results.get(GREEDY_NO_FADING)
    if len(runs) < 2:
        return [f"The no-fading test (`{SDQN_NO_FADING}`) has fewer than 2 seeds: not run yet.", ""], None
    gain, final = learning_gain(runs), final_estimate(runs)
    reference = (
        f"; greedy on the same env: {stats.format_ci(reference_estimate(greedy)[0], digits=2)} Mb"
        if greedy
        else ""
    )
    lines = [
        f"The same SDQN trained and evaluated without fading (`fading=False`, D1, {len(runs)} seeds): final "
        f"throughput {stats.format_ci(final, digits=2)} Mb{reference}; final vs first evaluation point: "
        f"{stats.format_ci(gain, percent=True)}.",
        "",
    ]
    if gain.has_ci and gain.low > 0:
        return lines, (
            f"without fading the same learner learns ({stats.format_ci(gain, percent=True)} over its "
            "untrained network, D1), so the fading noise in the reward is a measured cause"
        )
    return lines, (
        f"even without fading it does not learn measurably ({stats.format_ci(gain, percent=True)}, D1), "
        "so the fading noise alone does not explain it"
    )


def _speed_test(results: Results) -> tuple[list[str], str | None]:
    """F4: SDQN's throughput as a share of greedy's at each user speed (the default U, K, P_max)."""
    point = (DEFAULT_SCENARIO["n_uavs"], DEFAULT_SCENARIO["n_users"])
    power = DEFAULT_SCENARIO["max_tx_power_dbm"]
    shares = metrics.f4_shares(results)
    if len(shares) < 2:
        return [], None
    text = ", ".join(
        f"{stats.format_ci(e, percent=True).replace('+', '')} at {v:g} m/s" for v, e in shares.items()
    )
    lines = [
        f"SDQN's final throughput as a share of greedy's, by the users' maximum speed (F4, (U, K) = {point}, "
        f"P_max = {power:g} dBm; CI over SDQN's seeds): {text}.",
        "",
    ]
    slow, fast = shares[min(shares)], shares[max(shares)]
    if slow.has_ci and fast.has_ci and slow.low > fast.high:
        return lines, (
            f"its share of greedy's throughput falls as the users speed up ({slow.value:.0%} at "
            f"{min(shares):g} m/s, {fast.value:.0%} at {max(shares):g} m/s, F4), so it fails most where "
            "following the users matters most"
        )
    return lines, None


def _geometry_test(results: Results) -> tuple[list[str], str | None]:
    """D1: SDQN with the users' offsets added to its state, against SDQN; (lines, finding or None)."""
    plain, located = results.get(SDQN), results.get(SDQN_USER_OFFSETS)
    if len(plain) < 2 or len(located) < 2:
        return [
            f"The geometry test (`{SDQN_USER_OFFSETS}`) has fewer than 2 seeds: not run yet.",
            "",
        ], None
    est = metrics.final_ratio(located, plain)
    means = {k: final_estimate(results.get(k)) for k in (SDQN, SDQN_USER_OFFSETS)}
    gain = learning_gain(located)
    lines = [
        "A direct test (D1, beyond the paper): the same SDQN, hyperparameters and budget, with the "
        "horizontal offsets of the acting UAV's users appended to its state (`observe_user_offsets=True`, "
        f"{len(located)} seeds; commands below):",
        "",
        "| state | final throughput (Mb) [95 % CI] | seeds |",
        "|---|---|---|",
        f"| eq. 22 (the paper's) | {stats.format_ci(means[SDQN], digits=2)} | {len(plain)} |",
        f"| eq. 22 + users' offsets | {stats.format_ci(means[SDQN_USER_OFFSETS], digits=2)} "
        f"| {len(located)} |",
        "",
        f"With the offsets: {stats.format_ci(est, percent=True)} vs the paper's state; its final throughput "
        f"vs its first evaluation point: {stats.format_ci(gain, percent=True)}.",
        "",
    ]
    greedy = results.get(GREEDY)
    closed = (
        metrics.share_of_gap(
            means[SDQN_USER_OFFSETS].value, means[SDQN].value, reference_estimate(greedy)[0].value
        )
        if greedy
        else float("nan")
    )
    if est.has_ci and est.low > 0:
        share = "the main cause" if closed >= 0.5 else "a small part of the cause"
        finding = (
            f"adding the users' offsets to the state raises the final throughput by "
            f"{stats.format_ci(est, percent=True)} (D1) but closes {closed:.0%} of the gap to greedy, so the "
            f"missing user geometry is {share}"
        )
    elif est.has_ci and est.high < 0:
        finding = f"adding the users' offsets lowers it ({stats.format_ci(est, percent=True)}, D1)"
    else:
        finding = (
            f"adding the users' offsets does not change it measurably ({stats.format_ci(est, percent=True)}, "
            "D1), so the missing geometry alone does not explain the loss"
        )
    return lines, finding


def _bandit_test(results: Results, docs_dir: Path | None) -> tuple[list[str], str | None]:
    """D1: SDQN on greedy's own one-step problem, and how its Q-values rank actions; (lines, finding)."""
    runs, greedy = results.get(SDQN_BANDIT), results.get(GREEDY_NO_FADING)
    if len(runs) < 2 or not greedy:
        return [f"The one-step test (`{SDQN_BANDIT}`) has fewer than 2 seeds: not run yet.", ""], None
    final = final_estimate(runs)
    ceiling = reference_estimate(greedy)[0]
    lines = [
        "The easiest case (D1, `sdqn_bandit`): γ = 0, no fading and the users' offsets in the state, so the "
        "Q-value of an action is just its one-step reward, which greedy maximizes exactly; "
        f"{len(runs)} seeds, everything else the paper's. Final throughput "
        f"{stats.format_ci(final, digits=2)} Mb, greedy on the same env "
        f"{stats.format_ci(ceiling, digits=2)} Mb.",
        "",
    ]
    rows = None if docs_dir is None else _diagnostic_rows(docs_dir, "q_ranking.csv")
    if rows is None:
        return lines, None
    median = metrics.column_medians(rows)
    lines += [
        f"Its seed-0 network against the true one-step rewards of every valid action, at {len(rows)} turns "
        "of its own evaluation episodes (`python -m experiments.ablation`, data "
        "[`figures/q_ranking.csv`](figures/q_ranking.csv); medians over turns): the rewards differ across "
        f"actions by a std of {median['reward_std']:.2f} (reward units), while Q's differences between "
        f"actions err by {median['q_centred_rmse']:.2f} RMS (Q itself by {median['q_rmse']:.2f}); Spearman "
        f"ρ(Q, reward) = {median['spearman']:.2f}; the chosen action gives up "
        f"{median['regret_of_gap']:.0%} of the best − median reward gap.",
        "",
    ]
    if median["q_centred_rmse"] > median["reward_std"]:
        return lines, (
            f"even on greedy's own one-step problem (D1 `sdqn_bandit`: {final.value:.2f} Mb vs greedy's "
            f"{ceiling.value:.2f} Mb) its Q-values' differences between actions err by more "
            f"({median['q_centred_rmse']:.2f} RMS) than the actions differ ({median['reward_std']:.2f} std), "
            "so it cannot rank them: the action gap is below the approximation error of this network at "
            "this budget"
        )
    return lines, (
        f"on greedy's own one-step problem (D1 `sdqn_bandit`) it reaches {final.value:.2f} Mb vs greedy's "
        f"{ceiling.value:.2f} Mb, with Q-values that rank actions with Spearman ρ = {median['spearman']:.2f}"
    )


def _losses_section(results: Results, docs_dir: Path | None = None) -> list[str]:
    sdqn = results.get(SDQN)
    lines = [
        "## Where SDQN loses, and the likeliest reason",
        "",
        f"Measured in the generalization regime ({REGIME_TEXT[GENERALIZATION]}), where all the diagnostics "
        "below ran.",
        "",
    ]
    if docs_dir is not None:
        lines += _ablation_lines(docs_dir)
    findings = []
    for part in (
        _speed_test(results),
        _geometry_test(results),
        _snr_lines(docs_dir) if docs_dir else ([], None),
        _fading_test(results),
        _bandit_test(results, docs_dir),
    ):
        lines += part[0]
        findings += [part[1]] if part[1] else []
    if len(sdqn) < 2:
        return [*lines, "Fewer than 2 SDQN seeds: no comparison can be made.", ""]
    mine = metrics.per_seed(sdqn, metrics.final_throughput)
    rows, losses = [], []
    for key in (*F5_LEARNED, *F5_REFERENCES):
        runs = results.get(key)
        if key == SDQN or not runs:
            continue
        est = stats.ratio_ci(mine, metrics.comparison_samples(runs, SPECS[key].kind == "scripted"))
        verdict = stats.verdict_direction(est, +1)
        word = {
            "holds": "SDQN better",
            "does not hold": "**SDQN worse**",
            "inconclusive": "no clear difference",
        }
        rows.append(f"| {SPECS[key].label} | {stats.format_ci(est, percent=True)} | {word[verdict]} |")
        if verdict == stats.DOES_NOT_HOLD:
            losses.append((SPECS[key].label, est))
    lines += [
        "SDQN-3D's final throughput relative to every other scheme of F5 (mean(SDQN)/mean(other) − 1, "
        f"{stats.INTERVAL_METHOD}; a deterministic reference counts as a constant):",
        "",
        "| scheme | SDQN vs scheme [95 % CI] | reading |",
        "|---|---|---|",
        *rows,
        "",
    ]
    slope = stats.mean_ci(metrics.per_seed(sdqn, metrics.late_slope))
    gain = learning_gain(sdqn)
    lines += [
        "Measurements on SDQN's own training (F1/F5 runs):",
        "",
        f"- slope of its evaluation curve over the last third of training: "
        f"{stats.format_ci(slope, digits=3)} Mb per 100 episodes;",
        f"- final throughput vs its first evaluation point (before learning starts): "
        f"{stats.format_ci(gain, percent=True)}.",
        "",
    ]
    if not losses:
        return [*lines, "SDQN's final throughput is not below any scheme's with a CI excluding 0.", ""]
    names = ", ".join(f"{name} ({stats.format_ci(est, percent=True)})" for name, est in losses)
    if slope.has_ci and slope.low > 0:
        reason = (
            "its curve is still rising at the end of training (the slope's CI is above 0), so the likeliest "
            "limit is the training budget, not the method"
        )
    elif gain.has_ci and gain.low <= 0:
        reason = (
            "its final policy is not measurably better than its untrained network (the gain's CI reaches 0): "
            "with the paper's hyperparameters and this budget it did not learn a useful policy"
        )
    else:
        reason = (
            "it learned (gain above 0) and then plateaued (the late slope's CI reaches 0 or is negative): "
            "the "
            "limit is what this learner reaches with the paper's hyperparameters, not a short budget"
        )
    reason = "; ".join([reason, *findings])
    return [*lines, f"SDQN loses to: {names}. Likeliest reason, from the measurements above: {reason}.", ""]


# ---------------------------------------------------------------------- definitions, figures
def _fmt_share(row: Mapping[str, Any]) -> str:
    """``62 % [55, 70]`` from a table row's share of greedy (n/a with no greedy or no run)."""
    if not np.isfinite(row["share_of_greedy"]):
        return "n/a"
    ci = (
        f" [{100 * row['share_ci_low']:.0f}, {100 * row['share_ci_high']:.0f}]"
        if np.isfinite(row["share_ci_low"])
        else ""
    )
    return f"{100 * row['share_of_greedy']:.0f} %{ci}"


def _ladder_verdict(label: str, rows: Sequence[Mapping[str, Any]]) -> str:
    """Which rungs a configuration passes (≥ 80 % of greedy), among those it was run on."""
    run = [r for r in rows if r["n_seeds"]]
    failing = [r["rung"] for r in run if not r["share_of_greedy"] >= 0.8]
    if not run:
        return f"{label}: not run yet."
    unrun = [r["rung"] for r in rows if not r["n_seeds"]]
    if not failing:
        text = f"{label}: every rung run ({', '.join(r['rung'] for r in run)}) at ≥ 80 % of greedy"
        return text + (f"; not run yet: {', '.join(unrun)}." if unrun else ".")
    passing = [r["rung"] for r in run if r["share_of_greedy"] >= 0.8]
    text = f"{label}: the lowest rung below 80 % of greedy is **{failing[0]}**"
    if any(rung > failing[0] for rung in passing):  # rungs are L0..L3: string order is rung order
        later = [rung for rung in passing if rung > failing[0]]
        verb = "passes" if len(later) == 1 else "pass"
        return (
            f"{text}, yet {', '.join(later)} {verb}: the harder rungs are not solved through the easier ones."
        )
    return text + "."


def _ladder_lines(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The ladder table (``ladder.csv``): each configuration of ``LADDER_CONFIGS`` on each rung."""
    lines = [
        "The ladder (MODEL.md §14.2; each rung adds one difficulty; final throughput, mean and 95 % CI "
        "over seeds, and its share of greedy on the same env):",
        "",
        "| configuration | rung | adds | final (Mb) | seeds | greedy (Mb) | share of greedy |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        label = LADDER_CONFIGS[row["config"]][0]
        greedy = f"{row['greedy_mb']:.2f}" if np.isfinite(row["greedy_mb"]) else "n/a"
        adds = LADDER[row["rung"]][0]
        lines.append(
            _md_row((label, row["rung"], adds, _fmt_final(row), row["n_seeds"], greedy, _fmt_share(row)))
        )
    lines.append("")
    for config, (label, _, _) in LADDER_CONFIGS.items():
        lines += [_ladder_verdict(label, [r for r in rows if r["config"] == config]), ""]
    return lines


def _fmt_estimate(value: float, low: float, high: float, spec: str = ".2f") -> str:
    """``value [low, high]`` in ``spec``; the bracket only where the CI exists (two or more seeds)."""
    ci = f" [{low:{spec}}, {high:{spec}}]" if np.isfinite(low) else ""
    return f"{value:{spec}}{ci}"


def _md_row(cells: Sequence[Any]) -> str:
    """One Markdown table row."""
    return "| " + " | ".join(map(str, cells)) + " |"


def _fmt_delta(row: Mapping[str, Any]) -> str:
    """``-2.10 [-3.00, -1.20]`` from a removal row's paired change (``–`` for SDQN+ or no paired seed)."""
    if not row["paired_seeds"]:
        return "–"
    return _fmt_estimate(row["delta_mb"], row["delta_ci_low"], row["delta_ci_high"], "+.2f")


def _removal_lines(rows: Sequence[Mapping[str, Any]], seeds: int) -> list[str]:
    """The table of SDQN+ with one ingredient removed (``F7_removals.csv``), when F7 has its rows."""
    if len(rows) < 2:
        return []
    names = ",".join(split_key(row["variant"])[1] for row in rows[1:])
    few = sum(1 for row in rows[1:] if 0 < row["paired_seeds"] < seeds)
    lines = [
        "What each ingredient adds: SDQN+ with one ingredient removed, everything else as in "
        "`zoo_configs/sdqn_plus.yml` (generalization regime; data "
        "[`figures/F7_removals.csv`](figures/F7_removals.csv); "
        f"`python -m experiments.campaign --only F7 --variants {names} --seeds {seeds} -j 2`). The change is "
        "the run's final throughput minus SDQN+'s on the same training seed, mean and 95 % CI over the "
        "seeds both have:",
        "",
        "| variant | final throughput (Mb) [95 % CI] | seeds | share of greedy [95 % CI] "
        "| change vs SDQN+ (Mb) |",
        "|---|---|---|---|---|",
        *(
            _md_row((row["label"], _fmt_final(row), row["n_seeds"], _fmt_share(row), _fmt_delta(row)))
            for row in rows
        ),
        "",
        "![F7: SDQN+ with one ingredient removed](figures/F7_removals.png)",
        "",
    ]
    if few:
        lines += [
            f"{few} of these rows have fewer than {seeds} paired seeds: with one seed the change is one "
            f"reading without a CI. SDQN+'s own seeds span {rows[0]['seed_min_mb']:.2f}–"
            f"{rows[0]['seed_max_mb']:.2f} Mb, so a change smaller than that spread is not yet a finding.",
            "",
        ]
    return lines


def _fmt_final(row: Mapping[str, Any]) -> str:
    if not row["n_seeds"]:
        return "not run yet"
    return _fmt_estimate(row["final_mb"], row["final_ci_low"], row["final_ci_high"])


def _regression_lines(docs_dir: Path | None) -> list[str]:
    """The regression ceiling of ``python -m experiments.ablation --regression-ceiling``, when present."""
    rows = None if docs_dir is None else _diagnostic_rows(docs_dir, "regression_ceiling.csv")
    if not rows:
        return []
    fit = rows[0]
    table = [f"| {r['policy']} | {float(r['mean_mb']):.2f} |" for r in rows]
    return [
        "Why L0 fails, bounded from above (`python -m experiments.ablation --regression-ceiling`, data "
        "[`figures/regression_ceiling.csv`](figures/regression_ceiling.csv)): SDQN+'s network regressed on "
        f"the exact centred one-step reward of every valid action of {fit['turns']} turns (L0's env, "
        "full information: no exploration, no bootstrapping, no fading), then played on 10 validation "
        f"episodes. Fit RMSE {float(fit['rmse']):.3f} against a spread of the targets over actions of "
        f"{float(fit['reward_diff_std']):.3f} (std).",
        "",
        "| policy (validation episodes) | throughput (Mb) |",
        "|---|---|",
        *table,
        "",
    ]


def _decomposition_lines(docs_dir: Path | None) -> list[str]:
    """The move/gear decomposition of ``python -m experiments.ablation --decompose``, when present."""
    rows = None if docs_dir is None else _diagnostic_rows(docs_dir, "move_gear_decomposition.csv")
    if not rows:
        return []
    runs = list(dict.fromkeys(r["run"] for r in rows))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    mb = {(r["run"], r["policy"]): float(r["mean_mb"]) for r in rows}
    table = [f"| {p} | " + " | ".join(f"{mb[(run, p)]:.2f}" for run in runs) + " |" for p in policies]
    return [
        "Which head of trained SDQN+ loses (`python -m experiments.ablation --decompose "
        + " ".join(runs)
        + "`, data [`figures/move_gear_decomposition.csv`](figures/move_gear_decomposition.csv)): each "
        "final model played on 10 validation episodes alone, with the greedy reference's move and its own "
        "best gear for it, and with its own move and the greedy reference's best gear for that move "
        "(throughput, Mb).",
        "",
        "| policy | " + " | ".join(f"`{run}`" for run in runs) + " |",
        "|---|" + "---|" * len(runs),
        *table,
        "",
    ]


def _move_ranking_lines(docs_dir: Path | None) -> list[str]:
    """The move ranking of ``python -m experiments.ablation --move-ranking``, when present."""
    rows = None if docs_dir is None else _diagnostic_rows(docs_dir, "move_ranking.csv")
    if not rows:
        return []
    columns = (
        ("greedy_move_agreement", "its best move is greedy's", "{:.0%}"),
        ("spearman_moves", "Spearman ρ, Q vs greedy's score over the moves", "{:.2f}"),
        ("regret_of_spread", "regret of its move (share of the best − worst score)", "{:.2f}"),
        ("q_spread_moves", "Q spread over the moves (reward units)", "{:.1f}"),
        ("q_spread_gears", "Q spread over the gears of its move", "{:.1f}"),
        ("score_spread_of_best", "greedy's score spread over the moves ÷ the best", "{:.3f}"),
        ("mean_altitude_m", "mean altitude (m)", "{:.1f}"),
    )
    runs = [r["run"] for r in rows]
    return [
        "Do the learned moves follow the one-step gain greedy moves by? (`python -m experiments.ablation "
        "--move-ranking " + " ".join(runs) + "`, data [`figures/move_ranking.csv`](figures/move_ranking.csv)"
        "): each final model flies 2 validation episodes; at every turn of a UAV with users, the Q-value "
        "of each move (its best gear) against greedy's mean-channel score of that move (its best gear).",
        "",
        "| measure | " + " | ".join(f"`{run}`" for run in runs) + " |",
        "|---|" + "---|" * len(runs),
        *(
            f"| {label} | " + " | ".join(fmt.format(float(r[key])) for r in rows) + " |"
            for key, label, fmt in columns
        ),
        "",
    ]


GOAL_SHARE = 0.8
"""SDQN+'s goal (MODEL.md §14): a final throughput of at least this share of greedy's, unseen maps."""


def _goal_sentence(plus: Mapping[str, Any], budgets: Sequence[Mapping[str, Any]], seeds: int) -> str:
    """Whether SDQN+ reaches its goal at the paper's budget, else at the shortest longer budget that does
    (with the full number of seeds)."""
    if not np.isfinite(plus["share_of_greedy"]):
        return "Whether it reaches the goal is not known yet (no finished run of SDQN+ and greedy)."
    if plus["share_of_greedy"] >= GOAL_SHARE:
        return "The goal is reached within the paper's budget."
    missed = (
        f"At the paper's budget **the goal is not reached** (the point estimate is "
        f"{100 * plus['share_of_greedy']:.2f} % of greedy's throughput)"
    )
    own = [r for r in budgets if r["variant"] == SDQN_PLUS and r["budget"] != "paper"]
    longer = [r for r in own if r["n_seeds"] >= seeds and r["share_of_greedy"] >= GOAL_SHARE]
    if not longer:
        tried = bool(own)
        return missed + (", nor at a longer budget (below)." if tried else ".")
    best = min(longer, key=lambda r: r["episodes"])
    return (
        f"{missed}; **it is reached with {best['episodes']} training episodes**: {_fmt_final(best)} Mb, "
        f"{_fmt_share(best)} of greedy ({best['n_seeds']} seeds; below)."
    )


PAPER_REGIME_GOAL_SHARE = 0.9
"""SDQN+'s goal in the paper regime (MODEL.md §14): this share of greedy's throughput, same scenarios."""


def _paper_regime_goal(infos: Mapping[str, FigureInfo], budget: Mapping[str, Any] | None, seeds: int) -> str:
    """SDQN+ in the paper regime against its goal there, or the command that runs it."""
    row = _scheme(infos, SDQN_PLUS, PAPER_REGIME)
    goal = f"In the paper regime (MODEL.md §13) the goal is ≥ {100 * PAPER_REGIME_GOAL_SHARE:.0f} % of greedy"
    if row is None:
        command = paper_regime_command(budget, seeds, (figure_id("F7", PAPER_REGIME),))
        return (
            f"{goal}: **not run yet** (`{command}`; the whole regime's command, in the first paragraph, "
            "includes it)."
        )
    above = row["share_of_greedy"] >= PAPER_REGIME_GOAL_SHARE
    if row["n_seeds"] < seeds:  # a point estimate from too few seeds is no verdict either way
        verdict = f"**not established**: {row['n_seeds']} of the {seeds} seeds the goal asks for."
    else:
        verdict = "so the goal is reached there." if above else "**so the goal is not reached there**."
    return (
        f"{goal} on the same scenarios: SDQN+ reaches {_ci_text(row, 'share_of_greedy', share=True)} "
        f'({row["n_seeds"]} seeds; "The regimes side by side"), ' + verdict
    )


def _budgets_lines(budgets: Sequence[Mapping[str, Any]]) -> list[str]:
    """SDQN+ configurations at the paper's budget and at the longer ones kept in ``results/<budget>/``."""
    if not any(r["budget"] != "paper" for r in budgets):
        return []
    longer = next(r for r in budgets if r["budget"] != "paper")
    variant = split_key(longer["variant"])[1]
    return [
        "SDQN+ configurations trained for longer (e.g. `python -m experiments.campaign --episodes "
        f"{longer['episodes']} --only F7 --variants {variant} --seeds 5 -j 2 --results "
        f"results/{longer['budget']}`), evaluated on the same episodes against the same greedy; final = the "
        "mean of the evaluation points after 5/6 of each budget (data "
        "[`figures/F7_budgets_table.csv`](figures/F7_budgets_table.csv), curves "
        "[`figures/F7_budgets.csv`](figures/F7_budgets.csv)):",
        "",
        "| configuration | training episodes | final throughput (Mb) [95 % CI] | seeds "
        "| share of greedy [95 % CI] |",
        "|---|---|---|---|---|",
        *(
            f"| {r['label']} (`{r['variant']}`) | {r['episodes']} | {_fmt_final(r)} | {r['n_seeds']} | "
            f"{_fmt_share(r)} |"
            for r in budgets
        ),
        "",
        "![F7: SDQN+ by training budget](figures/F7_budgets.png)",
        "",
        "Right panel: the same curves against the share of each budget. ε decays over the same share of "
        "every budget (`exploration_fraction`), while the learning rate, buffer, target updates and "
        "`learning_starts` do not scale with it; curves that overlay there are paced by the exploration "
        "schedule, not by the number of gradient steps.",
        "",
    ]


def _sdqn_plus_section(
    infos: Mapping[str, FigureInfo],
    results: Results,
    docs_dir: Path | None,
    budget: Mapping[str, Any] | None,
    seeds: int,
    f4: int,
) -> list[str]:
    """SDQN+ (MODEL.md §14): headline, ladder, ablation, diagnostics, F7."""
    info = infos.get("F7")
    if info is None:
        return []
    ablation = {row["variant"]: row for row in info.extra["ablation"]}
    plus, paper = ablation[SDQN_PLUS], ablation[SDQN]
    lines = [
        "## What makes SDQN learn (SDQN+, beyond the paper)",
        "",
        "The goal (MODEL.md §14): a model-free configuration of `MaskedSharedDQN` at ≥ 80 % of greedy's "
        "throughput on unseen maps (the generalization regime). Ingredients were chosen on validation "
        "episodes (seeds 20000–20019), never on the evaluation episodes below. "
        f"SDQN+ (`make train ALGO=sdqn_plus`): {_fmt_final(plus)} Mb, {_fmt_share(plus)} of greedy "
        f"({plus['n_seeds']} seed(s)); the paper's SDQN: {_fmt_final(paper)} Mb, {_fmt_share(paper)}. "
        + _goal_sentence(plus, info.extra.get("budgets", []), seeds)
        + " "
        + _paper_regime_goal(infos, budget, seeds),
        "",
        *_budgets_lines(info.extra.get("budgets", [])),
        *_removal_lines(info.extra.get("removals", []), seeds),
        *_ladder_lines(info.extra["ladder"]),
    ]
    lines += [
        "How SDQN+ got here (generalization regime; data "
        "[`figures/F7_ablation.csv`](figures/F7_ablation.csv)): "
        "SDQN+, SDQN+ with one ingredient changed, SDQN+ v1 (`zoo_configs/sdqn_plus_v1.yml`, the first "
        "SDQN+), "
        "v1 with one ingredient replaced by a candidate (the two that won, a set encoder and a per-agent "
        "potential, are SDQN+) or removed, and the paper's SDQN:",
        "",
        "| variant | final throughput (Mb) [95 % CI] | seeds | share of greedy [95 % CI] |",
        "|---|---|---|---|",
        *(
            f"| {row['label']} | {_fmt_final(row)} | {row['n_seeds']} | {_fmt_share(row)} |"
            for row in info.extra["ablation"]
        ),
        "",
        *_regression_lines(docs_dir),
        *_decomposition_lines(docs_dir),
        *_move_ranking_lines(docs_dir),
        *_figure_section(info, results, budget, seeds, f4),
        *_commands("L", results, budget, seeds, f4),
    ]
    return lines


FLEET_PRESETS = ("fleet_10_50",)
"""The presets ``python -m experiments.fleet`` has a config for (README "Large fleets")."""


def _fleet_cell(row: Mapping[str, str], greedy_mb: float) -> str:
    """``mean [low, high] | share of greedy`` of one row of a fleet CSV."""
    mean, low, high = (float(row[k]) for k in ("mean", "ci_low", "ci_high"))
    return f"{mean:.2f} [{low:.2f}, {high:.2f}] | {100 * mean / greedy_mb:.0f} %"


def _fleet_section(docs_dir: Path | None) -> list[str]:
    """SDQN+ on a large fleet (``python -m experiments.fleet``), when its figure is there."""
    import json

    lines: list[str] = []
    for preset in FLEET_PRESETS if docs_dir is not None else ():
        rows = read_rows(docs_dir / "figures" / f"{preset}.csv")
        meta_path = docs_dir / "figures" / f"{preset}.json"
        if not rows or not meta_path.is_file():
            continue
        meta = json.loads(meta_path.read_text())
        by_policy: dict[str, list[dict[str, str]]] = {}
        for row in rows:
            by_policy.setdefault(row["policy"], []).append(row)
        curve = sorted(by_policy["sdqn_plus"], key=lambda r: float(r["episode"]))
        greedy = float(by_policy["greedy"][0]["mean"])
        best = max(curve, key=lambda r: float(r["mean"]))
        wall = meta.get("train_wall_s")
        cell = functools.partial(_fleet_cell, greedy_mb=greedy)
        lines += [
            f"### SDQN+ at U = {meta['n_uavs']}, K = {meta['n_users']} (preset `{preset}`)",
            "",
            f"`{meta['command']}`: one training seed ({meta['seed']}) of `{meta['conf_file']}`"
            + (f" with `{json.dumps(meta['params'])}`" if meta["params"] else "")
            + f", {meta['episodes']} episodes of {meta['turns_per_episode']} turns"
            + (f" ({wall / 60:.0f} min of training here)" if wall else "")
            + f", each checkpoint on the first {meta['n_eval_episodes']} evaluation episodes (MODEL.md §12; "
            "mean and 95 % bootstrap CI over those episodes, not over seeds: one seed is not a claim). "
            "The training command it ran:",
            "",
            f"```bash\n{meta['train_command'].replace(f'{ROOT}/', '')}\n```",
            "",
            f"![SDQN+ at {preset}](figures/{preset}.png)",
            "",
            "| policy | throughput (Mb) [95 % CI] | share of greedy |",
            "|---|---|---|",
            f"| SDQN+, final (episode {float(curve[-1]['episode']):g}) | {cell(curve[-1])} |",
            f"| SDQN+, best checkpoint (episode {float(best['episode']):g}) | {cell(best)} |",
            *(f"| {policy} | {cell(by_policy[policy][0])} |" for policy in ("greedy", "circular")),
            "",
            f"Data: [`figures/{preset}.csv`](figures/{preset}.csv), "
            f"[`figures/{preset}.json`](figures/{preset}.json).",
            "",
        ]
    return ["## Large fleets (beyond the paper)", "", *lines] if lines else []


def _definitions() -> list[str]:
    margin = f"{EQUIVALENCE_MARGIN:.0%}"
    return [
        "### How T1 is measured",
        "",
        f"- Evaluation (MODEL.md §12): deterministic actions on the same {len(EVAL_SEEDS)} episodes, "
        f"`env.reset(seed=s)` for s = {EVAL_SEEDS[0]}…{EVAL_SEEDS[-1]} (training seeds are 0, 1, …); "
        "throughput = Σ_t R(t) of an episode (Mb). A seed's value at a checkpoint is its mean over them.",
        "- *Final throughput* of a seed: the mean of its evaluation points after 5/6 of the budget "
        "(episodes 260–300 of 300, where ε = 0).",
        f"- *Episodes to converge*: the first evaluation point whose trailing mean over {CONVERGENCE_WINDOW} "
        f"points reaches {CONVERGENCE_LEVEL:.0%} of the seed's final throughput. It times the rise to a "
        "curve's own final level, so the convergence claims (C2, C6, C11) are inconclusive whenever a "
        "compared scheme shows no measurable learning (the 95 % CI of its final throughput vs its first, "
        'untrained, evaluation point reaches 0): a flat curve "converges" at once.',
        "- *First-interval sum rate*: the final model's mean R(t) over t < 60 s.",
        "- *Wall clock*: the seconds `sb3_sdqn.train` took for the run; runs share the machine (`-j 2`), "
        "so this is noisy.",
        f"- Intervals: {stats.INTERVAL_METHOD}; ratios resample the two groups of seeds independently.",
        '- Verdicts. Directional claims ("X gives +p %"): **holds** when the 95 % CI of the measured '
        "ratio lies wholly on the paper's side of 0; **does not hold** when it lies wholly on the other "
        "side; **inconclusive** when it contains 0 or could not be estimated (fewer than 2 seeds). The size "
        'of the effect is judged apart, in the column "paper value in CI". "No change" (C10): holds '
        f"when the CI lies within ±{margin}, does not hold when it lies wholly outside, else inconclusive. "
        '"At most" (C11): holds when the CI\'s upper end is ≤ the bound (250 episodes, scaled to the '
        "budget), does not hold when its lower end is above it, else inconclusive.",
        "",
    ]


def _commands(
    name: str, results: Results, budget: Mapping[str, Any] | None, seeds: int, f4: int
) -> list[str]:
    """The campaign command of one item, and the training command of each of its runs (seed 0)."""
    lines = ["Commands (the campaign for this item, then each training run it needs):", "", "```bash"]
    lines.append(campaign_command(budget, seeds, f4, name))
    for key in dict.fromkeys(FIGURE_RUNS.get(name, ())):
        runs = results.get(key)
        if not runs:
            lines.append(f"# {key}: {NOT_RUN} (the campaign above runs it)")
            continue
        if "train_command" not in runs[0].meta:
            continue
        lines += [f"# {key}, seed {runs[0].seed} (other seeds: --seed k):", _train_command(runs[0])]
    return [*lines, "```", ""]


def _train_command(run: RunData) -> str:
    """A run's training command, logging where the run lies now, relative to the repository if inside it.

    The command of its ``spec.json``, which the registry writes: a run moved to another variant when a
    config changed gets the command that trains its configuration with today's YAML (the move checked
    that configuration is unchanged), while ``meta.json`` keeps the command as it was run, which names the
    YAML of its day. The stored command also names the folder of the machine that ran it, which a clone
    elsewhere lacks.
    """
    spec = run.folder / SPEC
    argv = list(read_spec(run.folder)["train_argv"] if spec.is_file() else run.meta["train_argv"])
    logs = (run.folder / "logs").resolve()
    argv[argv.index("-f") + 1] = str(logs.relative_to(ROOT) if logs.is_relative_to(ROOT) else logs)
    return train_command(argv)


def _figure_section(
    info: FigureInfo, results: Results, budget: Mapping[str, Any] | None, seeds: int, f4: int
) -> list[str]:
    lines = [f"### {info.title}", ""]
    if info.png.endswith(".png"):
        lines += [f"![{info.title}](figures/{info.png})", ""]
    lines += [info.caption, "", f"Data: [`figures/{info.csv}`](figures/{info.csv}).", ""]
    return lines + _commands(info.id, results, budget, seeds, f4)


def _t1_section(
    infos: Mapping[str, FigureInfo],
    results: Results,
    docs_dir: Path,
    regime: str,
    budget: Mapping[str, Any] | None,
    seeds: int,
    f4: int,
) -> list[str]:
    """T1 in one regime: caption, table, data and commands."""
    name = figure_id("T1", regime)
    if name not in infos:
        return []
    info = infos[name]
    primary = " (the primary rows)" if regime == PAPER_REGIME else ""
    path = docs_dir / "figures" / info.png
    table = path.read_text() if path.is_file() else ""
    return [
        f"### T1 in the {regime} regime{primary}",
        "",
        info.caption,
        "",
        table,
        f"Data: [`figures/{info.csv}`](figures/{info.csv}).",
        "",
        *_commands(name, results, budget, seeds, f4),
    ]


def write_report(
    results_dir: Path, docs_dir: Path, infos: Mapping[str, FigureInfo], seeds: int = 5, f4_seeds: int = 3
) -> Path:
    """Write ``docs_dir/RESULTS.md`` from the results and the figures :func:`make_figures` wrote."""
    results = Results.load(results_dir)
    budget = results.budget()
    lines = [
        "# Results: does the paper's SDQN hold up?",
        "",
        "<!-- Generated by `python -m experiments --no-campaign` (`make figures`) from the campaign's "
        "results; do not edit by hand. -->",
        "",
        *_regimes_paragraph(infos, results, budget, seeds, f4_seeds, docs_dir),
        "The paper (Rizvi & Boyle) states its gains in words; its figures are blank in the source. This "
        "report "
        "reruns every figure with this project's code (MODEL.md §12), and tests each stated number (MODEL.md "
        "§11) "
        "with confidence intervals over training seeds. Every variant has the same hyperparameters (the "
        "paper's, "
        "`zoo_configs/`) and budget unless the paper varies them; nothing was tuned to agree with the paper.",
        "",
        f"This report's results: `{campaign_command(budget, seeds, f4_seeds)}` (resumable: finished runs are "
        "skipped). The full campaign at the paper's budget is `make figures`; `make figures-smoke` runs the "
        "same pipeline at a tiny budget into `results/smoke*`.",
        "",
        *_budget_section(results, infos),
        "## T1: the paper's claims",
        "",
        'The sensitivity row S1 repeats C7 with `channel="paper"` (MODEL.md §4: eq. 3 as printed, which both '
        "reference codes run).",
        "",
        *(
            line
            for regime in REGIMES
            for line in _t1_section(infos, results, docs_dir, regime, budget, seeds, f4_seeds)
        ),
        *_regimes_table(infos),
        *_definitions(),
        *_losses_section(results, docs_dir),
        *_commands("D1", results, budget, seeds, f4_seeds),
        *_sdqn_plus_section(infos, results, docs_dir, budget, seeds, f4_seeds),
        *_fleet_section(docs_dir),
        "## Figures",
        "",
    ]
    for name in _ITEMS:
        if name in infos and infos[name].png.endswith(".png"):
            lines += _figure_section(infos[name], results, budget, seeds, f4_seeds)
    lines += _wall_section(results)
    path = docs_dir / "RESULTS.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path
