"""The verdict rules: the significance level, the ordering and the equivalence tests.

An ordering "x has fewer than y" holds where a two-sided test rejects equality with x the lower,
is :data:`OPPOSITE` where it rejects it with x the higher, and is inconclusive otherwise; an
equality claim is read by two one-sided tests within :data:`EQUIVALENCE_MARGIN`.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence

from scipy import stats

__all__ = ["ALPHA", "EQUIVALENCE_MARGIN", "OPPOSITE", "POWER_SEEDS", "equivalence_verdict",
           "fewer_verdict", "welch_p"]

OPPOSITE = "opposite to the paper"
"""An ordering claim whose test rejects equality in the direction opposite to the paper's."""

ALPHA = 0.05
"""Significance level of every verdict."""
EQUIVALENCE_MARGIN = 0.10
"""Goal rewards count as "nearly the same" within this fraction of the baseline's mean."""
POWER_SEEDS = (5, 10)
"""Seeds per method the power line is worked out for."""


def welch_p(x: Sequence[float], y: Sequence[float]) -> float:
    """Two-sided Welch p-value of mean(x) = mean(y); nan where a spread is undefined."""
    if len(x) < 2 or len(y) < 2:
        return math.nan
    return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def fewer_verdict(x: Sequence[float], y: Sequence[float],
                  p: float | None = None) -> tuple[str, float]:
    """Verdict on "x has fewer than y", with the p-value it was read at.

    ``p``: the p to read (e.g. Holm-adjusted); default the two-sided Welch p. It holds where
    p < :data:`ALPHA` and x's mean is the lower, is :data:`OPPOSITE` where p < :data:`ALPHA`
    and x's is the higher, and is inconclusive otherwise.
    """
    p = welch_p(x, y) if p is None else p
    if p < ALPHA:
        return ("holds" if sum(x) / len(x) < sum(y) / len(y) else OPPOSITE), p
    return "inconclusive", p


def equivalence_verdict(x: Sequence[float], y: Sequence[float],
                        margin: float = EQUIVALENCE_MARGIN) -> str:
    """Verdict on "mean(x) is nearly mean(y)".

    With m = ``margin`` · |mean(y)|, it holds where the 90 % Welch interval of the difference
    lies within ± m (two one-sided tests at :data:`ALPHA`), does not hold where it lies wholly
    outside ± m (the difference exceeds the margin, one-sided at :data:`ALPHA`), and is
    inconclusive otherwise: a significant difference smaller than m still counts as near.
    """
    if len(x) < 2 or len(y) < 2:
        return "inconclusive"
    m = margin * abs(statistics.fmean(y))
    if statistics.stdev(x) == statistics.stdev(y) == 0:  # no interval: the means decide
        return "holds" if abs(statistics.fmean(x) - statistics.fmean(y)) <= m else "does not hold"
    low, high = stats.ttest_ind(x, y, equal_var=False).confidence_interval(1 - 2 * ALPHA)
    if -m <= low and high <= m:
        return "holds"
    return "does not hold" if low > m or high < -m else "inconclusive"
