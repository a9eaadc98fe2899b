"""Statistics over seeds: the paper's aggregate of an evaluation series and robust measures.

Paper (appendix 7.2.3): per run and cell (terrain, T), the evaluation series of crashes (and of
goal reward) gets a rolling average of window 5, and the last 10 values of that are summed;
then mean ± standard error over seeds (SE = sample std / sqrt(n)).

Beyond the paper, with rliable's definitions (Agarwal et al., 2021) computed with numpy (rliable
itself pins old numpy/arch versions): the interquartile mean (IQM), its percentile-bootstrap
confidence interval over seeds, and the probability of improvement between two methods' runs.
And, to size a study, the difference two methods' spreads let it detect (normal approximation).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence

import numpy as np

__all__ = [
    "PAPER_POINTS",
    "bootstrap_ci",
    "detectable_difference",
    "iqm",
    "mean_se",
    "nan_mean_se",
    "paper_aggregate",
    "power_for",
    "probability_of_improvement",
]

PAPER_POINTS = 14
"""Evaluation points the paper's aggregation reads (rolling window 5, then the last 10)."""


def paper_aggregate(series: Sequence[float], window: int = 5, last: int = 10) -> float:
    """Rolling mean of ``window`` (shorter at the start), then the sum of the last ``last``."""
    x = np.asarray(series, dtype=float)
    if x.size == 0:
        raise ValueError("paper_aggregate: empty evaluation series")
    csum = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(1, x.size + 1)
    start = np.maximum(0, idx - window)
    rolling = (csum[idx] - csum[start]) / (idx - start)
    return float(rolling[-last:].sum())


def mean_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error (sample std / sqrt(n); NaN for a single value, which has none)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("mean_se: no values")
    se = float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else math.nan
    return float(x.mean()), se


def nan_mean_se(arr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error over axis 0, ignoring NaN (NaN where no run has a value).

    Where one run has a value its SE is 0, not :func:`mean_se`'s NaN: a figure's band then
    closes on the line instead of breaking it.
    """
    count = np.sum(~np.isnan(arr), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(arr, axis=0) / np.where(count > 0, count, np.nan)
        dev = np.nansum((arr - mean) ** 2, axis=0)
        se = np.where(count > 1, np.sqrt(dev / np.maximum(count - 1, 1)) / np.sqrt(count), 0.0)
    return mean, se


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: drop ``int(0.25 n)`` values from each end, average the rest."""
    x = np.sort(np.asarray(values, dtype=float))
    k = int(0.25 * x.size)
    return float(x[k:x.size - k].mean())


def bootstrap_ci(values: Sequence[float], stat: Callable[[np.ndarray], float] = iqm,
                 reps: int = 2000, alpha: float = 0.05, seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap ``1 - alpha`` interval of ``stat`` over resampled values.

    Resamples the values (seeds) with replacement: rliable's stratified bootstrap with one
    stratum, as each cell is bootstrapped on its own. One value has no interval (NaN, NaN):
    resampling it gives it back every time, a width of 0 that no seed-to-seed spread shows.
    """
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    samples = x[rng.integers(0, x.size, size=(reps, x.size))]
    stats = np.array([stat(s) for s in samples])
    return float(np.quantile(stats, alpha / 2)), float(np.quantile(stats, 1 - alpha / 2))


def probability_of_improvement(x: Sequence[float], y: Sequence[float]) -> float:
    """P(X < Y) + ½ P(X = Y) over all pairs (lower is better, e.g. crashes)."""
    a = np.asarray(x, dtype=float)[:, None]
    b = np.asarray(y, dtype=float)[None, :]
    return float(((a < b) + 0.5 * (a == b)).mean())


def detectable_difference(sd_a: float, sd_b: float, n: int, alpha: float = 0.05,
                          power: float = 0.8) -> float:
    """The smallest difference of means that a two-sided test at ``alpha`` finds with ``power``.

    With ``n`` runs of each method whose runs spread by ``sd_a`` and ``sd_b``; normal
    approximation, so with few runs a t-test needs somewhat more.
    """
    z = statistics.NormalDist()
    return (z.inv_cdf(1 - alpha / 2) + z.inv_cdf(power)) * math.sqrt((sd_a**2 + sd_b**2) / n)


def power_for(difference: float, sd_a: float, sd_b: float, n: int, alpha: float = 0.05) -> float:
    """The power of that test for a true ``difference`` (the far tail left out).

    Runs that do not spread at all (a short study whose robots never crash) find any nonzero
    difference for sure, and a zero one at the test's own rate in the near tail.
    """
    z = statistics.NormalDist()
    spread = math.sqrt((sd_a**2 + sd_b**2) / n)
    if spread == 0:
        return 1.0 if difference else alpha / 2
    return z.cdf(abs(difference) / spread - z.inv_cdf(1 - alpha / 2))
