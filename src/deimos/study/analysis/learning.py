"""The learning stage: whether a method crashed less, or only learned to walk later.

Two checks on the primary cell, beside the paper aggregate:

- **Walk start and crashes.** A run's walk start
  (:func:`~deimos.study.analysis.training.walk_start`) is the first iteration whose training
  base tracking passes :data:`~deimos.study.definition.WALK_TRACKING`; v1's runs did not log
  it and use their curriculum turn, where the level that fell while the robots stood begins to
  rise (v1's ρ = −0.51 was found with it). Spearman's ρ between
  it and the run's paper aggregate of crashes, per method and pooled over the baseline's and the
  proposed method's runs (:func:`walk_correlations`). A significantly negative pooled ρ says a
  later walker crashed less, so a difference of crashes may measure learning speed.
- **Tail trend** (:func:`tail_trend`): over the last :data:`TAIL_SHARE` of a run's iterations,
  its evaluations in the cell. *Within*: each value of the rolled series (the paper's rolling
  mean of window 5, over the whole series) there lies within ±:data:`TAIL_BAND` of their mean.
  *Rising*: the Theil–Sen slope of the raw crashes per evaluation on the iteration has a 95 %
  interval above 0 (Theil–Sen, not OLS: a few outlying evaluations do not make a trend). A run
  has *converged* where it is within and not rising.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy import stats

from deimos.study.analysis.inference import trend
from deimos.study.analysis.load import Cell, Observations, Run
from deimos.study.analysis.paper import Aggregates
from deimos.study.analysis.training import walk_start
from deimos.study.definition import BASELINE, METHOD

__all__ = ["EXACT_SPEARMAN", "POOLED", "TAIL_BAND", "TAIL_SHARE", "learning_flag", "spearman",
           "tail_trend", "trend_table", "walk_correlations"]

TAIL_SHARE = 0.4
"""The share of a run's iterations, at its end, that the tail-trend check reads."""
TAIL_BAND = 0.2
"""How far (a share of their mean) the tail's rolled crashes may stray and still be flat."""
POOLED = f"{BASELINE} + {METHOD}"
"""The ``method`` of the pooled row of :func:`walk_correlations`."""
EXACT_SPEARMAN = 8
"""Up to this many runs, Spearman's p is exact (every pairing of the ranks); above it, scipy's
t approximation (with 3 runs that would give p = 0 for ρ = ±1, against an exact 1/3)."""


def spearman(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Spearman's ρ and its two-sided p (exact up to :data:`EXACT_SPEARMAN` pairs)."""
    rho = float(stats.spearmanr(x, y).statistic)
    if len(x) > EXACT_SPEARMAN:
        return rho, float(stats.spearmanr(x, y).pvalue)
    rx, ry = stats.rankdata(x), stats.rankdata(y)
    rx, ry = rx - rx.mean(), ry - ry.mean()
    norm = math.sqrt(float(rx @ rx) * float(ry @ ry))
    perms = np.asarray(list(itertools.permutations(ry)))
    rhos = perms @ rx / norm
    return rho, float(np.mean(np.abs(rhos) >= abs(rho) - 1e-12))


def _rolled(values: Sequence[float], window: int = 5) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    csum = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(1, x.size + 1)
    start = np.maximum(0, idx - window)
    return (csum[idx] - csum[start]) / (idx - start)


def tail_trend(points: Sequence[tuple[int, float]], share: float = TAIL_SHARE,
               band: float = TAIL_BAND) -> dict | None:
    """The tail-trend check of one run's (iteration, crashes) evaluations, in order.

    The tail is the evaluations at iterations >= (1 - ``share``) x the last one. None with
    fewer than 3 points there.
    """
    if not points:
        return None
    its = [p[0] for p in points]
    rolled = _rolled([p[1] for p in points])
    start = (1 - share) * its[-1]
    keep = [i for i, it in enumerate(its) if it >= start]
    if len(keep) < 3:
        return None
    x = [its[i] for i in keep]
    y = [points[i][1] for i in keep]
    r = rolled[keep]
    mean = float(r.mean())
    deviation = float(np.max(np.abs(r - mean)) / mean) if mean > 0 else (
        0.0 if np.all(r == 0) else math.inf)
    slope = trend(x, y)
    rising = slope is not None and slope.low > 0
    within = deviation <= band
    return {"tail_from": x[0], "tail_points": len(keep), "tail_rolled_mean": mean,
            "max_deviation": deviation,
            "slope_per_100": math.nan if slope is None else 100 * slope.slope,
            "slope_low_per_100": math.nan if slope is None else 100 * slope.low,
            "slope_high_per_100": math.nan if slope is None else 100 * slope.high,
            "within": within, "rising": rising, "converged": within and not rising}


def trend_table(evals: Observations, agg: Aggregates,
                progress: Mapping[Run, Mapping[str, np.ndarray]], cell: Cell) -> list[dict]:
    """``table_learning``: per run in ``cell``, its walk start, crashes and tail trend."""
    series = evals.by_iteration(["crashes"], lambda r: (int(r["iteration"]), r["crashes"]))
    rows = []
    for run in sorted(agg.crashes.get(cell, {})):
        check = tail_trend(series.get(cell, {}).get(run, []))
        rows.append({"method": run[0], "seed": run[1],
                     "walk_start": walk_start(progress.get(run, {})),
                     "crashes": agg.crashes[cell][run],
                     **(check or {"tail_from": None, "tail_points": 0,
                                  "tail_rolled_mean": math.nan, "max_deviation": math.nan,
                                  "slope_per_100": math.nan, "slope_low_per_100": math.nan,
                                  "slope_high_per_100": math.nan, "within": None,
                                  "rising": None, "converged": None})})
    return rows


def walk_correlations(rows: Sequence[dict]) -> list[dict]:
    """Spearman ρ (and p) of walk start with crashes, per method and pooled (:data:`POOLED`).

    Over the runs of :func:`trend_table` that began to walk; a method with fewer than 3 such
    runs, or a constant side, gives no row.
    """
    turned = [r for r in rows if r["walk_start"] is not None]
    groups = {m: [r for r in turned if r["method"] == m]
              for m in sorted({r["method"] for r in turned})}
    groups[POOLED] = [r for r in turned if r["method"] in (BASELINE, METHOD)]
    out = []
    for method, runs in groups.items():
        x, y = [r["walk_start"] for r in runs], [r["crashes"] for r in runs]
        if len(runs) < 3 or len(set(x)) < 2 or len(set(y)) < 2:
            continue
        rho, p = spearman(x, y)
        out.append({"method": method, "runs": len(runs), "rho": rho, "p": p})
    return out


def learning_flag(correlations: Sequence[dict], alpha: float = 0.05) -> dict | None:
    """The pooled row where its ρ is significantly negative (a later walker crashed less)."""
    pooled = next((r for r in correlations if r["method"] == POOLED), None)
    return pooled if pooled and pooled["rho"] < 0 and pooled["p"] < alpha else None
