"""The tests the verdicts read: Welch's interval, the permutation test, Holm, OLS, trends.

Each returns plain numbers; :mod:`deimos.study.analysis.claims` turns them into words.

- :func:`welch_interval`: the difference of means with its two-sided Welch t-interval (its p
  is below α exactly where the interval excludes 0).
- :func:`permutation_p`: the two-sided permutation test of the difference of means over run
  labels, complete (every relabelling) up to :data:`EXACT_LIMIT` relabellings, else Monte
  Carlo with a fixed seed.
- :func:`holm`: Holm's step-down adjusted p-values (family-wise error at α over a family).
- :func:`ols_interval`: ordinary least squares and the t-interval of one coefficient.
- :func:`trend`: the Theil–Sen slope of a series with its interval (Sen's, via scipy).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy import stats

__all__ = ["EXACT_LIMIT", "MONTE_CARLO_REPS", "Coefficient", "Difference", "Trend", "holm",
           "ols_interval", "permutation_p", "trend", "welch_interval"]

EXACT_LIMIT = 200_000
"""The permutation test enumerates every relabelling up to this many (20 runs in two groups
of 10 make 184 756), and samples above it."""
MONTE_CARLO_REPS = 100_000
"""Random relabellings of the Monte-Carlo permutation test (seed 0)."""


class Difference(NamedTuple):
    """mean(x) − mean(y) with its two-sided Welch interval and p-value."""

    difference: float
    low: float
    high: float
    p: float


def welch_interval(x: Sequence[float], y: Sequence[float], alpha: float = 0.05) -> Difference:
    """mean(x) − mean(y), its ``1 - alpha`` Welch interval and two-sided p (NaN: no spread)."""
    diff = float(np.mean(x) - np.mean(y))
    if len(x) < 2 or len(y) < 2 or np.std(x) == np.std(y) == 0:
        return Difference(diff, math.nan, math.nan, math.nan)
    res = stats.ttest_ind(x, y, equal_var=False)
    ci = res.confidence_interval(1 - alpha)
    return Difference(diff, float(ci.low), float(ci.high), float(res.pvalue))


def permutation_p(x: Sequence[float], y: Sequence[float], limit: int = EXACT_LIMIT,
                  reps: int = MONTE_CARLO_REPS, seed: int = 0) -> tuple[float, bool]:
    """Two-sided permutation p of mean(x) = mean(y) over run labels, and whether it is exact.

    The share of relabellings (the observed one included) whose |difference of means| is at
    least the observed one (within 1e-9 relative, so ties from rounding count). Complete
    where C(n_x + n_y, n_x) <= ``limit``; else ``reps`` random relabellings with ``seed``,
    p = (1 + hits) / (1 + reps).
    """
    pooled = np.asarray([*x, *y], dtype=float)
    n, k = pooled.size, len(x)
    if k == 0 or k == n:
        raise ValueError("permutation_p: both groups need a value")
    total = pooled.sum()

    def diffs(sums: np.ndarray) -> np.ndarray:
        return np.abs(sums / k - (total - sums) / (n - k))

    observed = diffs(np.asarray([pooled[:k].sum()]))[0]
    tol = 1e-9 * max(1.0, observed)
    if math.comb(n, k) <= limit:
        idx = np.fromiter(itertools.chain.from_iterable(itertools.combinations(range(n), k)),
                          dtype=np.int64).reshape(-1, k)
        return float(np.mean(diffs(pooled[idx].sum(axis=1)) >= observed - tol)), True
    rng = np.random.default_rng(seed)
    sums = np.empty(reps)
    for i in range(0, reps, 10_000):
        m = min(10_000, reps - i)
        perm = np.argsort(rng.random((m, n)), axis=1)[:, :k]
        sums[i:i + m] = pooled[perm].sum(axis=1)
    hits = int(np.sum(diffs(sums) >= observed - tol))
    return (1 + hits) / (1 + reps), False


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's adjusted p-values, in the given order (NaN stays NaN and is not counted).

    Sorted ascending, the i-th of m gets max over j <= i of min(1, (m - j + 1) p_j); a
    hypothesis is rejected at family-wise α where its adjusted p is below α.
    """
    known = [(p, i) for i, p in enumerate(pvalues) if not math.isnan(p)]
    m = len(known)
    out = [math.nan] * len(pvalues)
    running = 0.0
    for rank, (p, i) in enumerate(sorted(known)):
        running = max(running, min(1.0, (m - rank) * p))
        out[i] = running
    return out


class Coefficient(NamedTuple):
    """One OLS coefficient, its SE, the residual degrees of freedom and its t-interval."""

    estimate: float
    se: float
    df: int
    low: float
    high: float


def ols_interval(x: np.ndarray, y: Sequence[float], column: int,
                 alpha: float = 0.05) -> Coefficient | None:
    """Least squares ``y ≈ x β`` and the ``1 - alpha`` t-interval of ``β[column]``.

    ``x`` is the design matrix (its intercept column included). SE from s² (XᵀX)⁻¹ with
    s² = RSS / (n − p). None where ``x`` is rank-deficient or leaves no residual degree of
    freedom.
    """
    x = np.asarray(x, dtype=float)
    yv = np.asarray(y, dtype=float)
    n, p = x.shape
    if n <= p or np.linalg.matrix_rank(x) < p:
        return None
    beta = np.linalg.lstsq(x, yv, rcond=None)[0]
    resid = yv - x @ beta
    df = n - p
    s2 = float(resid @ resid) / df
    se = math.sqrt(s2 * float(np.linalg.inv(x.T @ x)[column, column]))
    half = float(stats.t.ppf(1 - alpha / 2, df)) * se
    est = float(beta[column])
    return Coefficient(est, se, df, est - half, est + half)


class Trend(NamedTuple):
    """A Theil–Sen slope per unit of x and its interval."""

    slope: float
    low: float
    high: float


def trend(x: Sequence[float], y: Sequence[float], alpha: float = 0.05) -> Trend | None:
    """The Theil–Sen slope of y on x with its ``1 - alpha`` interval; None under 3 points."""
    if len(x) < 3 or len(set(x)) < 2:
        return None
    slope, _, low, high = stats.theilslopes(y, x, alpha=1 - alpha)
    return Trend(float(slope), float(low), float(high))
