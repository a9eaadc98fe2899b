"""Per run: each run's crashes beside its goal reward and training terrain level.

A mean over seeds cannot tell a safer policy from a slower one: a run that tracks its goals less
moves less and may crash less. So every run's paper aggregates are kept (``table_runs``: one
row per run and cell) beside its training terrain level (a run whose curriculum stalled trained
on easier ground), and per method, cell and group the Pearson correlation of crashes with goal
reward over the runs (``table_correlations``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from deimos.study.analysis.load import Run
from deimos.study.analysis.paper import Aggregates
from deimos.study.analysis.training import lowest_level_iteration, tail_mean

__all__ = ["correlation_table", "pearson", "run_table", "terrain_level"]


def terrain_level(cols: Mapping[str, np.ndarray]) -> tuple[float, int | None]:
    """A run's training terrain level over its last 10 % of iterations, and where it was lowest.

    NaN and None where the run (its ``progress.csv``) did not log the level.
    """
    level = tail_mean(cols["train/terrain_level"]) if "train/terrain_level" in cols else None
    return float("nan") if level is None else level, lowest_level_iteration(cols)


def run_table(agg: Aggregates, progress: Mapping[Run, Mapping[str, np.ndarray]]) -> list[dict]:
    """``table_runs``: one row per run and cell, its aggregates and training terrain level."""
    cells = sorted(agg.crashes)
    runs = sorted({run for cell in cells for run in agg.crashes[cell]})
    level = {run: terrain_level(progress.get(run, {})) for run in runs}
    return [{"terrain": cell[0], "goal_period": cell[1], "method": run[0], "seed": run[1],
             "crashes": agg.crashes[cell][run],
             **{f"reward_{g}": agg.rewards[g].get(cell, {}).get(run, float("nan"))
                for g in sorted(agg.rewards)},
             "train_terrain_level": level[run][0], "train_lowest_level_iteration": level[run][1]}
            for cell in cells for run in runs if run in agg.crashes[cell]]


def pearson(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Pearson's correlation of paired values; None for fewer than 3 pairs or a constant side."""
    if len(x) != len(y):
        raise ValueError(f"pearson: {len(x)} x values but {len(y)} y values")
    n = len(x)
    if n < 3 or max(x) == min(x) or max(y) == min(y):
        return None
    mx, my = sum(x) / n, sum(y) / n
    sxy = sum((a - mx) * (b - my) for a, b in zip(x, y, strict=True))
    sxx, syy = sum((a - mx) ** 2 for a in x), sum((b - my) ** 2 for b in y)
    return sxy / math.sqrt(sxx * syy)


def correlation_table(agg: Aggregates) -> list[dict]:
    """``table_correlations``: per method, group and cell, Pearson r of crashes with reward."""
    cells = sorted(agg.crashes)
    methods = sorted({run[0] for cell in cells for run in agg.crashes[cell]})
    rows = []
    for m in methods:
        for g in sorted(agg.rewards):
            for cell in cells:
                pairs = [(c, agg.rewards[g][cell][run])
                         for run, c in sorted(agg.crashes[cell].items())
                         if run[0] == m and run in agg.rewards[g].get(cell, {})]
                r = pearson([p[0] for p in pairs], [p[1] for p in pairs])
                rows.append({"method": m, "group": g, "terrain": cell[0],
                             "goal_period": cell[1], "runs": len(pairs),
                             "pearson_r": float("nan") if r is None else r})
    return rows
