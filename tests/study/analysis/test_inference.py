"""The verdicts' tests on small cases worked out by hand or by an independent route."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from deimos.study.analysis.inference import (
    holm,
    ols_interval,
    permutation_p,
    trend,
    welch_interval,
)


def test_the_complete_permutation_test_of_two_runs_against_two() -> None:
    # x = {1, 2}, y = {3, 4}: the 6 relabellings give differences of means -2, -1, 0, 0, 1, 2;
    # |d| >= 2 in 2 of them.
    p, exact = permutation_p([1, 2], [3, 4])
    assert exact and p == pytest.approx(2 / 6)
    # x = {1, 2, 3} against y = {10}: the 4 relabellings are which value is y. y = 10:
    # 2 - 10 = -8; y = 3: 13/3 - 3 = 4/3; y = 2: 14/3 - 2 = 8/3; y = 1: 5 - 1 = 4. Only the
    # observed one reaches |d| = 8.
    p, exact = permutation_p([1, 2, 3], [10])
    assert exact and p == pytest.approx(1 / 4)


def test_the_monte_carlo_permutation_test_is_seeded_and_near_the_complete_one() -> None:
    rng = np.random.default_rng(3)
    x, y = rng.normal(0, 1, 6).tolist(), rng.normal(1, 1, 6).tolist()
    exact, is_exact = permutation_p(x, y)
    sampled, is_sampled_exact = permutation_p(x, y, limit=10, reps=20_000)
    assert is_exact and not is_sampled_exact
    assert sampled == permutation_p(x, y, limit=10, reps=20_000)[0]  # fixed seed
    # 20 000 draws: SE of a share near p is sqrt(p (1 - p) / 20 000) < 0.004.
    assert abs(sampled - exact) < 0.015
    assert sampled > 0  # (1 + hits) / (1 + reps): never 0


def test_holm_by_hand() -> None:
    # Sorted 0.01, 0.03, 0.04 with m = 3: 0.03, max(0.03, 0.06) = 0.06, max(0.06, 0.04) = 0.06.
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    adjusted = holm([0.02, math.nan])  # NaN is not a member of the family
    assert adjusted[0] == pytest.approx(0.02) and math.isnan(adjusted[1])


def test_welch_interval_excludes_zero_exactly_where_p_is_below_alpha() -> None:
    d = welch_interval([1.0, 2.0, 3.0], [4.0, 5.0, 6.0, 7.0])
    assert d.difference == pytest.approx(-3.5)
    # SE = sqrt(1/3 + (5/3)/4) = sqrt(0.75); df by Welch–Satterthwaite:
    # 0.75² / ((1/3)²/2 + (5/12)²/3) = 4.9655...
    se = math.sqrt(0.75)
    df = 0.75 ** 2 / ((1 / 3) ** 2 / 2 + (5 / 12) ** 2 / 3)
    half = stats.t.ppf(0.975, df) * se
    assert (d.low, d.high) == pytest.approx((-3.5 - half, -3.5 + half))
    assert (d.p < 0.05) == (d.high < 0)


def test_ols_without_covariates_is_the_pooled_t_interval() -> None:
    a, b = [3.0, 5.0, 4.0, 6.0], [1.0, 2.0, 2.5]
    x = np.column_stack([np.ones(7), [1, 1, 1, 1, 0, 0, 0]])
    c = ols_interval(x, [*a, *b], column=1)
    assert c is not None and c.df == 5
    ref = stats.ttest_ind(a, b, equal_var=True).confidence_interval(0.95)
    assert c.estimate == pytest.approx(np.mean(a) - np.mean(b))
    assert (c.low, c.high) == pytest.approx((ref.low, ref.high))


def test_ols_with_covariates_agrees_with_frisch_waugh_lovell() -> None:
    # A made-up ANCOVA: crashes ~ 1 + method + base + arm over 8 runs.
    method = np.array([0, 0, 0, 0, 1, 1, 1, 1], dtype=float)
    base = np.array([5.0, 6.0, 5.5, 6.5, 4.5, 5.0, 6.0, 5.2])
    arm = np.array([6.5, 6.6, 6.2, 6.9, 6.4, 6.8, 6.1, 6.6])
    crashes = np.array([500.0, 610.0, 540.0, 650.0, 380.0, 430.0, 560.0, 450.0])
    x = np.column_stack([np.ones(8), method, base, arm])
    c = ols_interval(x, crashes, column=1)
    assert c is not None and c.df == 4
    # FWL: the method's coefficient is the slope of y's residual on the method's residual,
    # each residualised on (1, base, arm); its SE is s / ||method residual||.
    z = np.column_stack([np.ones(8), base, arm])

    def resid(v: np.ndarray) -> np.ndarray:
        return v - z @ np.linalg.lstsq(z, v, rcond=None)[0]

    rm, ry = resid(method), resid(crashes)
    slope = float(rm @ ry / (rm @ rm))
    s2 = float(((ry - slope * rm) ** 2).sum()) / 4
    assert c.estimate == pytest.approx(slope)
    assert c.se == pytest.approx(math.sqrt(s2 / float(rm @ rm)))
    assert c.high - c.estimate == pytest.approx(stats.t.ppf(0.975, 4) * c.se)
    # Rank-deficient (arm = a copy of base) or no residual left: no interval.
    assert ols_interval(np.column_stack([np.ones(8), method, base, base]), crashes, 1) is None
    assert ols_interval(x[:4], crashes[:4], 1) is None


def test_theil_sen_trend_by_hand() -> None:
    t = trend([0, 1, 2, 3, 4], [10, 12, 14, 16, 18])  # every pairwise slope is 2
    assert t is not None and (t.slope, t.low, t.high) == pytest.approx((2, 2, 2))
    flat = trend([0, 1, 2, 3, 4, 5], [10, 12, 10, 12, 10, 12])
    assert flat is not None and flat.low <= 0 <= flat.high
    assert trend([0, 1], [1, 2]) is None
