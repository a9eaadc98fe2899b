"""Crashes at equal tracking: fewer crashes, or only less tracking.

A policy that tracks its goals less moves less and crashes less, and a policy early in training
crashes less than the same policy later. A method can thus lead the paper's crash table only
because its runs learned more slowly. This section fits, per cell, a linear model of crashes on
the goal rewards (one term per goal group) to every evaluation point of the baseline's runs,
and gives each run's mean residual: how many crashes per evaluation it has above (+) or below
(−) what the baseline's runs have at the same goal rewards. A baseline run is measured against
the line of the other baseline runs (leave one run out), so that its residual is out of sample
like every other method's, and the baseline's spread is not shrunk by its own fit. Every point
of a run's evaluation series counts (a repeated iteration once, the later record), so the
early, slower policies of every run also place the line. The fit is linear: where a method's
points lie outside the baseline's range of rewards it extrapolates, so the table gives the
share of points inside it. The difference's SE leaves out the line's own uncertainty; a
bootstrap over runs (both methods' runs resampled, the line refitted each time) gives an
interval that holds it (:func:`difference_interval`).

Beside the line, an ANCOVA over runs (:func:`ancova_table`): per cell and method, ordinary
least squares of each run's paper aggregate of crashes on an indicator of the method, an
intercept and the run's paper aggregates of every goal reward (crashes ~ method + base + arm),
over the method's and the baseline's runs; the method's coefficient with its t-interval is the
difference at equal tracking. :func:`reading` reads either interval against the raw difference.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from deimos.study.analysis.inference import ols_interval
from deimos.study.analysis.load import Cell, Observations, Run
from deimos.study.analysis.paper import Aggregates
from deimos.study.analysis.stats import mean_se
from deimos.study.definition import BASELINE

__all__ = [
    "BOOTSTRAP_REPS",
    "MIN_BOOTSTRAP_BASELINE",
    "NOT_RESOLVED",
    "NO_LEAD",
    "OPPOSITE",
    "SAFER",
    "ancova_table",
    "combined_reading",
    "difference_interval",
    "difference_table",
    "fit_line",
    "reading",
]

SAFER = "safer at equal tracking"
NO_LEAD = "no lead at equal tracking"
OPPOSITE = "more crashes at equal tracking (opposite to the paper)"
NOT_RESOLVED = "not resolved"


def reading(low: float, high: float, raw: float) -> str:
    """What an adjusted interval [low, high] of (method − baseline) crashes says.

    :data:`SAFER` where it lies below 0 (the paper's direction); :data:`OPPOSITE` where it lies
    above 0; :data:`NO_LEAD` only where it holds 0 and excludes the raw difference ``raw`` (the
    lead before adjusting); else :data:`NOT_RESOLVED`, as with a missing interval.
    """
    if any(math.isnan(v) for v in (low, high)):
        return NOT_RESOLVED
    if high < 0:
        return SAFER
    if low > 0:
        return OPPOSITE
    if not math.isnan(raw) and not low <= raw <= high:
        return NO_LEAD
    return NOT_RESOLVED


def combined_reading(readings: Sequence[str]) -> str:
    """One reading where every form gives it, else :data:`NOT_RESOLVED` (they disagree)."""
    return readings[0] if readings and len(set(readings)) == 1 else NOT_RESOLVED


def ancova_table(agg: Aggregates, baseline: str = BASELINE, alpha: float = 0.05) -> list[dict]:
    """``table_ancova``: per cell and method, crashes ~ 1 + method + every goal reward over runs.

    Over the method's and ``baseline``'s runs in the cell, each run's paper aggregates; the
    method's coefficient (crashes of the method's runs minus the baseline's at the same
    rewards), its SE, residual degrees of freedom and ``1 - alpha`` t-interval, beside the raw
    difference of means. NaN where the runs do not determine the fit (e.g. too few runs).
    """
    groups = sorted(agg.rewards)
    rows = []
    for cell in sorted(agg.crashes):
        base = [run for run in sorted(agg.crashes[cell]) if run[0] == baseline]
        for method in sorted({run[0] for run in agg.crashes[cell]} - {baseline}):
            own = [run for run in sorted(agg.crashes[cell]) if run[0] == method]
            if len(base) < 2 or len(own) < 2:
                continue
            runs = own + base
            x = np.column_stack([np.ones(len(runs)), [float(r[0] == method) for r in runs],
                                 *([agg.rewards[g][cell].get(r, math.nan) for r in runs]
                                   for g in groups)])
            y = [agg.crashes[cell][r] for r in runs]
            fit = None if np.isnan(x).any() else ols_interval(x, y, column=1, alpha=alpha)
            raw = float(np.mean(y[:len(own)]) - np.mean(y[len(own):]))
            rows.append({"terrain": cell[0], "goal_period": cell[1], "method": method,
                         "runs": len(own), "baseline_runs": len(base),
                         "difference": fit.estimate if fit else math.nan,
                         "difference_se": fit.se if fit else math.nan,
                         "df": fit.df if fit else 0,
                         "ci_low": fit.low if fit else math.nan,
                         "ci_high": fit.high if fit else math.nan, "raw_difference": raw})
    return rows

BOOTSTRAP_REPS = 2000
"""Resamples of the bootstrap interval of each difference at equal tracking."""
MIN_BOOTSTRAP_BASELINE = 3
"""Baseline runs the interval needs: with two, every usable resample holds both (a left-out
line needs another run), so the line would never be refitted."""

Points = dict[Cell, dict[Run, list[tuple[list[float], float]]]]
"""Cell -> run -> (goal reward per group, crashes) per evaluation point."""


def fit_line(rewards: Sequence[Sequence[float]], crashes: Sequence[float]) -> np.ndarray | None:
    """Least squares ``crashes ≈ c0 + Σ c_g reward_g``; ``(1 + groups,)`` or None if singular.

    None where the points do not determine the coefficients with a residual left over (no more
    points than coefficients, or a reward column that is constant or a combination of the
    others).
    """
    x = np.column_stack([np.ones(len(rewards)), np.asarray(rewards, dtype=float)])
    y = np.asarray(crashes, dtype=float)
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"fit_line: {x.shape[0]} reward rows but {y.shape[0]} crash counts")
    if x.shape[0] <= x.shape[1] or np.linalg.matrix_rank(x) < x.shape[1]:
        return None
    return np.linalg.lstsq(x, y, rcond=None)[0]


def difference_table(evals: Observations, groups: Sequence[str], baseline: str = BASELINE,
                     reps: int = BOOTSTRAP_REPS) -> tuple[list[dict], list[Cell]] | None:
    """``table_equal_tracking``'s rows, and the cells whose line is not determined.

    Per cell with two ``baseline`` runs or more, one row per method (runs, residual, difference
    with SE and bootstrap interval, raw difference, share inside range, the line's
    coefficients); the cells whose baseline points do not determine the line come second.
    None without goal groups or without such a cell.
    """
    points = _points(evals, groups)
    if not groups or not any(sum(run[0] == baseline for run in runs) >= 2
                             for runs in points.values()):
        return None
    table: list[dict] = []
    undetermined: list[Cell] = []
    for cell in sorted(points):
        runs = points[cell]
        base_runs = [run for run in runs if run[0] == baseline]
        if len(base_runs) < 2:
            continue
        fits = {None: _fit(runs, base_runs)}  # None: every baseline run; else all but one
        fits.update({run: _fit(runs, [b for b in base_runs if b != run]) for run in base_runs})
        if any(coef is None for coef in fits.values()):
            undetermined.append(cell)
            continue
        coef = fits[None]
        base = np.asarray([p[0] for run in base_runs for p in runs[run]], dtype=float)
        low, high = base.min(axis=0), base.max(axis=0)
        resid: dict[str, list[float]] = defaultdict(list)
        raw: dict[str, list[float]] = defaultdict(list)
        inside: dict[str, list[bool]] = defaultdict(list)
        for run, pts in sorted(runs.items()):
            r = np.asarray([p[0] for p in pts], dtype=float)
            c = np.asarray([p[1] for p in pts], dtype=float)
            line = fits[run] if run[0] == baseline else coef
            resid[run[0]].append(float(np.mean(c - line[0] - r @ line[1:])))
            raw[run[0]].append(float(np.mean(c)))
            inside[run[0]] += np.all((r >= low) & (r <= high), axis=1).tolist()
        for method in sorted(resid):
            m, se = mean_se(resid[method])
            low_ci = high_ci = math.nan
            kept = 0
            if method == baseline:
                diff = diff_se = raw_diff = raw_se = math.nan
            else:
                diff, diff_se = _difference(resid[method], resid[baseline])
                raw_diff, raw_se = _difference(raw[method], raw[baseline])
                own = [run for run in runs if run[0] == method]
                if len(own) >= 2 and len(base_runs) >= MIN_BOOTSTRAP_BASELINE:
                    low_ci, high_ci, kept = difference_interval(runs, base_runs, own, reps)
            table.append({"terrain": cell[0], "goal_period": cell[1], "method": method,
                          "runs": len(resid[method]), "residual_mean": m, "residual_se": se,
                          "difference": diff, "difference_se": diff_se,
                          "difference_ci_low": low_ci, "difference_ci_high": high_ci,
                          "difference_ci_resamples": kept,
                          "raw_difference": raw_diff, "raw_difference_se": raw_se,
                          "inside_range": sum(inside[method]) / len(inside[method]),
                          **{f"coef_{name}": v for name, v in
                             zip(["intercept", *groups], coef.tolist(), strict=True)}})
    return table, undetermined


def difference_interval(runs: dict[Run, list[tuple[list[float], float]]], base_runs: list[Run],
                        method_runs: list[Run], reps: int = BOOTSTRAP_REPS, alpha: float = 0.05,
                        seed: int = 0) -> tuple[float, float, int]:
    """Percentile-bootstrap ``1 - alpha`` interval of a method's difference at equal tracking.

    Each resample draws the baseline's runs and the method's runs with replacement (each run
    with all its points), refits the line to the drawn baseline runs (a run drawn twice counts
    twice), and takes the method's mean residual minus the baseline's; a drawn baseline run is
    measured against the line of the drawn runs other than itself (every copy of it left
    out), as in the table. Resamples whose lines the points do not determine (e.g. one
    baseline run drawn every time) are drawn again, up to ``reps`` more. Returns the interval
    and the resamples it rests on; NaN, NaN, 0 if none is left.
    """
    rng = np.random.default_rng(seed)
    nb, nm = len(base_runs), len(method_runs)
    # All draws up front, in the order a loop drawing again on failure would take them.
    draws = [(rng.integers(0, nb, nb), rng.integers(0, nm, nm)) for _ in range(2 * reps)]
    kb = np.stack([np.bincount(b, minlength=nb) for b, _ in draws]).astype(float)
    km = np.stack([np.bincount(m, minlength=nm) for _, m in draws]).astype(float)
    base, own = _Moments.stack([runs[r] for r in base_runs]), _Moments.stack(
        [runs[r] for r in method_runs])
    # The drawn baseline runs' sums (R resamples), and for each run the sums of the others,
    # added up afresh: subtracting its copies from the total would leave rounding error that
    # can make a rank-deficient rest look full rank.
    coef, ok = _solve(np.einsum("ri,ijk->rjk", kb, base.xtx), kb @ base.xty, kb @ base.n)
    others = kb[:, None, :] * (1 - np.eye(nb))  # (R, left-out run, counted run)
    left_coef, left_ok = _solve(np.einsum("rij,jkl->rikl", others, base.xtx),
                                others @ base.xty, others @ base.n)
    drawn = kb > 0
    valid = ok & np.all(left_ok | ~drawn, axis=1)
    base_resid = base.y_mean - np.einsum("ij,rij->ri", base.x_mean, left_coef)
    ref = np.where(drawn, kb * base_resid, 0.0).sum(axis=1) / nb
    mine = (km * (own.y_mean - coef @ own.x_mean.T)).sum(axis=1) / nm
    diffs = (mine - ref)[valid][:reps]
    if not diffs.size:
        return math.nan, math.nan, 0
    return (float(np.quantile(diffs, alpha / 2)), float(np.quantile(diffs, 1 - alpha / 2)),
            int(diffs.size))


class _Moments(NamedTuple):
    """Runs' points reduced to what least-squares fits and mean residuals need, one row each."""

    n: np.ndarray  # (runs,) points per run
    xtx: np.ndarray  # (runs, d, d) with the intercept's column of ones
    xty: np.ndarray  # (runs, d)
    x_mean: np.ndarray  # (runs, d)
    y_mean: np.ndarray  # (runs,)

    @classmethod
    def stack(cls, runs: list[list[tuple[list[float], float]]]) -> _Moments:
        """The moments of each run's points."""
        xs = [np.column_stack([np.ones(len(p)), np.asarray([q[0] for q in p], float)])
              for p in runs]
        ys = [np.asarray([q[1] for q in p], dtype=float) for p in runs]
        return cls(np.asarray([len(p) for p in runs], dtype=float),
                   np.stack([x.T @ x for x in xs]),
                   np.stack([x.T @ y for x, y in zip(xs, ys, strict=True)]),
                   np.stack([x.mean(axis=0) for x in xs]), np.asarray([y.mean() for y in ys]))


def _solve(xtx: np.ndarray, xty: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched least-squares lines from sums of moments, and where the points determine them.

    A line is determined, as :func:`fit_line` has it, by more points than coefficients and a
    full-rank ``xtx``; elsewhere the coefficients are those of an identity system (unused).
    """
    d = xtx.shape[-1]
    ok = (n > d) & (np.linalg.matrix_rank(xtx) == d)
    safe = np.where(ok[..., None, None], xtx, np.eye(d))
    return np.linalg.solve(safe, xty[..., None])[..., 0], ok


def _fit(runs: dict[Run, list[tuple[list[float], float]]], fitted: list[Run],
         ) -> np.ndarray | None:
    """:func:`fit_line` over the points of the runs ``fitted``."""
    pts = [p for run in fitted for p in runs[run]]
    return fit_line([r for r, _ in pts], [c for _, c in pts])


def _difference(values: Sequence[float], reference: Sequence[float]) -> tuple[float, float]:
    """Mean of ``values`` minus mean of ``reference``, and the two SEs combined.

    The SE is NaN where either side has a single run, which has no SE.
    """
    (m, se), (m_ref, se_ref) = mean_se(values), mean_se(reference)
    return m - m_ref, math.hypot(se, se_ref)


def _points(evals: Observations, groups: Sequence[str]) -> Points:
    """Each run's evaluation points per cell, one per iteration (the later record wins)."""
    keys = [f"goal_reward/{g}" for g in groups]
    return evals.by_iteration(["crashes", *keys], lambda r: ([r[k] for k in keys], r["crashes"]))
