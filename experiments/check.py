"""Plumbing check of a report folder: every figure, CSV and table is there and well-formed.

``python -m experiments.check DOCS`` (``make figures-smoke`` runs it on the smoke output) exits 1 and
lists the problems if a file is missing, a PNG does not decode, a CSV lacks its columns or holds a
non-finite number where one is required, T1 lacks a claim, or ``RESULTS.md`` misses a figure. It checks
form, not science: the numbers of a smoke campaign mean nothing. What is expected (the figures, their
columns, the claims) is :mod:`experiments.registry`'s; nothing here reads the results folder.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from experiments.metrics import NOT_RUN
from experiments.registry import CLAIMS, CSV_COLUMNS, PLOTS, TABLES

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MIN_PNG_BYTES = 10_000
CI = ("ci_low", "ci_high")
VERDICTS = {"holds", "does not hold", "inconclusive"}


def _check_png(path: Path) -> list[str]:
    import matplotlib.image

    if not path.is_file():
        return [f"{path}: missing"]
    data = path.read_bytes()
    if not data.startswith(PNG_SIGNATURE) or len(data) < MIN_PNG_BYTES:
        return [f"{path}: not a PNG of at least {MIN_PNG_BYTES} bytes ({len(data)} bytes)"]
    image = matplotlib.image.imread(path)
    if image.ndim != 3 or min(image.shape[:2]) < 200:
        return [f"{path}: image of shape {image.shape}, expected at least 200 × 200 pixels"]
    return []


TEXT_COLUMNS = {
    "variant",
    "label",
    "interval_over",
    "kind",
    "access",
    "policy",
    "id",
    "claim",
    "paper",
    "verdict",
    "paper_in_ci",
    "paired_reading",
}
PAIRED = ("paired_measured", "paired_ci_low", "paired_ci_high")
"""T1's supplementary paired ratio: n/a for a claim without two groups of seeds (C10–C12)."""


def _numeric_problems(name: str, table: pd.DataFrame, columns: tuple[str, ...], strict: bool) -> list[str]:
    """Every expected numeric column must be numeric and finite (intervals: only when ``strict``)."""
    problems = []
    for column in columns:
        if column in TEXT_COLUMNS:
            continue
        if not pd.api.types.is_numeric_dtype(table[column]):
            problems.append(f"{name}: column {column!r} is not numeric")
            continue
        bad = ~np.isfinite(table[column].to_numpy(dtype=float))
        if column in PAIRED or (column in (*CI, "measured") and not strict):
            bad[:] = False  # an interval may be n/a (fewer than 2 seeds) outside the strict check
        if bad.any():
            problems.append(f"{name}: column {column!r} has {int(bad.sum())} non-finite value(s)")
    return problems


def _check_csv(path: Path, name: str, strict: bool) -> list[str]:
    if not path.is_file():
        return [f"{path}: missing"]
    try:
        table = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return [f"{path}: empty file (no header)"]
    missing = [c for c in CSV_COLUMNS[name] if c not in table.columns]
    if missing:
        return [f"{path}: missing columns {missing}"]
    if table.empty:  # lenient: a figure whose runs are all still to come (e.g. the paper regime's)
        return [f"{path}: no rows"] if strict else []
    return _numeric_problems(str(path), table, CSV_COLUMNS[name], strict)


def _check_t1(figures: Path, claims: list[str], name: str = "T1", strict: bool = True) -> list[str]:
    """A claims table (``T1``, ``T1_paper``): every claim with a verdict (lenient: or not run yet)."""
    problems = []
    path = figures / f"{name}.csv"
    table = pd.read_csv(path) if path.is_file() else pd.DataFrame()
    allowed = VERDICTS if strict else VERDICTS | {NOT_RUN}
    if "verdict" in table and not set(table["verdict"]) <= allowed:
        problems.append(
            f"{name}.csv: verdicts {sorted(set(table['verdict']) - allowed)} are not in {sorted(allowed)}"
        )
    if "id" in table and list(table["id"]) != claims:
        problems.append(f"{name}.csv: claims {list(table['id'])}, expected {claims}")
    markdown = (figures / f"{name}.md").read_text() if (figures / f"{name}.md").is_file() else ""
    problems += [f"{name}.md: no row for {c}" for c in claims if f"| {c} |" not in markdown]
    return problems


def _check_report(docs: Path, claims: list[str]) -> list[str]:
    path = docs / "RESULTS.md"
    if not path.is_file():
        return [f"{path}: missing"]
    text = path.read_text()
    problems = [f"{path}: figure {f} not embedded" for f in PLOTS if f"](figures/{f}.png)" not in text]
    problems += [f"{path}: T1 row {c} missing" for c in claims if f"| {c} |" not in text]
    for needle in ("channel='paper'", "Wall time of the campaign here", "python -m sb3_sdqn.train"):
        if needle not in text:
            problems.append(f"{path}: no {needle!r}")
    return problems


def check_outputs(docs: Path, strict: bool = True) -> list[str]:
    """Problems with the report folder ``docs`` (empty list: all well-formed).

    :param strict: also require finite intervals everywhere (a smoke campaign has ≥ 2 seeds per variant).
    """
    figures = docs / "figures"
    claims = [c.id for c in CLAIMS]
    problems: list[str] = []
    for name in PLOTS:
        problems += _check_png(figures / f"{name}.png")
    for name in (*PLOTS, *TABLES):
        problems += _check_csv(figures / f"{name}.csv", name, strict)
    for name in TABLES:
        problems += _check_t1(figures, claims, name, strict)
    problems += _check_report(docs, claims)
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.check", description=__doc__.split("\n\n")[0])
    parser.add_argument("docs", type=Path)
    parser.add_argument(
        "--lenient", action="store_true", help="allow n/a intervals (< 2 seeds) and figures not run yet"
    )
    args = parser.parse_args(argv)
    problems = check_outputs(args.docs, strict=not args.lenient)
    for problem in problems:
        print(problem)
    print(f"{args.docs}: {'OK' if not problems else f'{len(problems)} problem(s)'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
