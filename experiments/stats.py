"""Statistics of the results report: bootstrap confidence intervals over seeds and the verdict rule.

Every interval here is a 95 % percentile bootstrap from ``scipy.stats.bootstrap`` (10 000 resamples,
fixed generator seed, so a report is reproducible). The resampling unit is the training seed (one
number per seed: its mean over the fixed evaluation episodes, MODEL.md §12); claim ratios resample the
two groups of seeds independently (``paired=False``), the verdict rule fixed before any run: two
variants' runs of one seed do not share a training trajectory. In the paper regime they do share the
seed's scenario (MODEL.md §13.3), so T1 shows the same ratio paired by seed beside it, as a
supplementary reading (``experiments.metrics.paired_by_seed``), never as the verdict.

With fewer than 2 values an interval cannot be estimated: it is ``(nan, nan)``, printed "n/a", and any
verdict on it is "inconclusive".
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
N_RESAMPLES = 10_000
METHOD = "percentile"
BOOTSTRAP_SEED = 12_345
INTERVAL_METHOD = (
    f"{CONFIDENCE:.0%} percentile bootstrap over seeds (scipy.stats.bootstrap, {N_RESAMPLES} resamples)"
)
"""How the report and the captions name the interval."""

HOLDS, DOES_NOT_HOLD, INCONCLUSIVE = "holds", "does not hold", "inconclusive"


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its 95 % bootstrap interval (``nan`` bounds: not estimable)."""

    value: float
    low: float
    high: float
    n: int
    """Sample size behind the estimate (seeds, or groups' smaller size for a ratio)."""

    @property
    def has_ci(self) -> bool:
        return math.isfinite(self.low) and math.isfinite(self.high)


def _clean(values: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=float).ravel()
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}={array!r} is invalid: expected finite numbers")
    return array


def _bootstrap(
    samples: tuple[np.ndarray, ...], statistic: Callable[..., np.ndarray], paired: bool = False
) -> tuple[float, float]:
    result = stats.bootstrap(
        samples,
        statistic,
        paired=paired,
        vectorized=True,
        confidence_level=CONFIDENCE,
        n_resamples=N_RESAMPLES,
        method=METHOD,
        rng=np.random.default_rng(BOOTSTRAP_SEED),
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def _mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis)


def mean_ci(values: Sequence[float] | np.ndarray) -> Estimate:
    """Mean of ``values`` and its 95 % percentile bootstrap CI; ``nan`` bounds for fewer than 2 values.

    A constant sample gives the degenerate interval (c, c).

    :raises ValueError: if ``values`` is empty or not finite.
    """
    x = _clean(values, "values")
    if x.size == 0:
        raise ValueError("values=[] is invalid: expected at least one number")
    if x.size < 2:
        return Estimate(float(x[0]), math.nan, math.nan, 1)
    if np.all(x == x[0]):  # scipy warns on degenerate data; the interval is the point itself
        return Estimate(float(x[0]), float(x[0]), float(x[0]), x.size)
    low, high = _bootstrap((x,), _mean)
    return Estimate(float(x.mean()), low, high, x.size)


def ratio_of_means(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """``mean(a)/mean(b) − 1`` along ``axis``: the one definition of every ratio claim (vectorized)."""
    return np.mean(a, axis=axis) / np.mean(b, axis=axis) - 1.0


def ratio_ci(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> Estimate:
    """Relative difference of means ``mean(a)/mean(b) − 1`` with a 95 % bootstrap CI (groups resampled apart).

    Used for every "X gives +p % over Y" claim: a = X's per-seed values, b = Y's.
    With fewer than 2 values in either group the bounds are ``nan``.

    :raises ValueError: on an empty or non-finite group, or a group with mean 0.
    """
    x, y = _clean(a, "a"), _clean(b, "b")
    if x.size == 0 or y.size == 0:
        raise ValueError(f"a has {x.size} and b has {y.size} values: expected at least one each")
    if y.mean() == 0:
        raise ValueError(f"b={y!r} is invalid: its mean is 0, the ratio is undefined")
    value = float(ratio_of_means(x, y))
    n = min(x.size, y.size)
    if n < 2:
        return Estimate(value, math.nan, math.nan, n)
    if np.all(x == x[0]) and np.all(y == y[0]):
        return Estimate(value, value, value, n)
    if np.any(y <= 0):  # a resample of b could have mean ≤ 0: the ratio would blow up
        raise ValueError(f"b={y!r} is invalid: ratio intervals need positive values")
    low, high = _bootstrap((x, y), ratio_of_means)
    return Estimate(value, low, high, n)


def statistic_ci(
    samples: Sequence[np.ndarray], statistic: Callable[..., np.ndarray], paired: bool
) -> Estimate:
    """Any vectorized statistic (signature ``f(*samples, axis=-1)``) with its 95 % bootstrap CI."""
    arrays = tuple(np.asarray(s, dtype=float) for s in samples)
    value = float(statistic(*arrays, axis=-1))
    n = min(a.shape[-1] for a in arrays)
    if n < 2:
        return Estimate(value, math.nan, math.nan, n)
    low, high = _bootstrap(arrays, statistic, paired=paired)
    return Estimate(value, low, high, n)


# ---------------------------------------------------------------------- verdicts
def verdict_direction(estimate: Estimate, paper_sign: int) -> str:
    """Verdict on a directional claim ("X beats Y", "X converges slower than Y").

    - holds: the 95 % CI lies wholly on the paper's side of 0 (excludes 0 in the paper's direction);
    - does not hold: the CI lies wholly on the other side of 0;
    - inconclusive: the CI contains 0, or it could not be estimated (fewer than 2 seeds).

    The size of the effect is judged apart (is the paper's value inside the CI?), not by the verdict.

    :param paper_sign: +1 if the paper claims a positive difference, −1 a negative one.
    """
    if paper_sign not in (1, -1):
        raise ValueError(f"paper_sign={paper_sign!r} is invalid: expected +1 or -1")
    if not estimate.has_ci:
        return INCONCLUSIVE
    low, high = paper_sign * estimate.low, paper_sign * estimate.high
    low, high = min(low, high), max(low, high)
    if low > 0:
        return HOLDS
    if high < 0:
        return DOES_NOT_HOLD
    return INCONCLUSIVE


def verdict_equivalence(estimate: Estimate, margin: float) -> str:
    """Verdict on a "no change" claim (e.g. "no learning in the first 50 episodes").

    - holds: the CI lies wholly inside [−margin, +margin];
    - does not hold: the CI lies wholly outside it (no overlap);
    - inconclusive: otherwise, or no CI.
    """
    if not margin > 0:
        raise ValueError(f"margin={margin!r} is invalid: expected a number > 0")
    if not estimate.has_ci:
        return INCONCLUSIVE
    if -margin <= estimate.low and estimate.high <= margin:
        return HOLDS
    if estimate.low > margin or estimate.high < -margin:
        return DOES_NOT_HOLD
    return INCONCLUSIVE


def verdict_at_most(estimate: Estimate, bound: float) -> str:
    """Verdict on "the quantity is at most ``bound``" (e.g. "converged by ~250 episodes").

    holds: CI upper ≤ bound; does not hold: CI lower > bound; else inconclusive.
    """
    if not estimate.has_ci:
        return INCONCLUSIVE
    if estimate.high <= bound:
        return HOLDS
    if estimate.low > bound:
        return DOES_NOT_HOLD
    return INCONCLUSIVE


def contains(estimate: Estimate, value: float) -> bool | None:
    """Whether ``value`` lies in the CI; ``None`` when there is no CI."""
    if not estimate.has_ci:
        return None
    return estimate.low <= value <= estimate.high


def format_ci(estimate: Estimate, percent: bool = False, digits: int = 1) -> str:
    """``"+12.3 % [+4.0, +20.1]"`` (percent) or ``"12.3 [4.0, 20.1]"``; ``"n/a"`` for a missing CI."""
    scale = 100.0 if percent else 1.0
    sign = "+" if percent else ""
    unit = " %" if percent else ""
    value = f"{estimate.value * scale:{sign}.{digits}f}{unit}"
    if not estimate.has_ci:
        return f"{value} [CI n/a, n = {estimate.n}]"
    return f"{value} [{estimate.low * scale:{sign}.{digits}f}, {estimate.high * scale:{sign}.{digits}f}]"
