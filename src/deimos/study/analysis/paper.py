"""The paper's aggregate per run and cell, its table over seeds, robust statistics and finals.

The paper's table (rolling 5, then the sum of the last 10, mean ± SE over seeds) and rliable's
IQM, bootstrap CI and probability of improvement per cell (:mod:`deimos.study.analysis.stats`);
the final-policy table from each run's ``final_eval.jsonl`` (5x each cell's env-steps).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

from deimos.study.analysis.load import Cell, Observations, Run
from deimos.study.analysis.stats import (
    bootstrap_ci,
    iqm,
    mean_se,
    probability_of_improvement,
)

__all__ = ["Aggregates", "aggregate", "final_table", "paper_table", "robust_table"]


@dataclass(frozen=True)
class Aggregates:
    """Each run's paper aggregate of crashes and of each group's goal reward, per cell."""

    crashes: dict[Cell, dict[Run, float]]
    rewards: dict[str, dict[Cell, dict[Run, float]]]
    """Group -> cell -> run -> the aggregate of its goal reward (0 to 10)."""
    groups: list[str]
    methods: list[str]
    """The methods with evaluations, sorted."""

    def values(self, cell: Cell, method: str, key: str = "crashes") -> list[float]:
        """``method``'s runs' aggregates of ``key`` in ``cell``, by seed.

        ``key``: ``crashes`` or ``reward_<group>``; a run without that reward gives NaN.
        """
        runs = sorted(run for run in self.crashes.get(cell, {}) if run[0] == method)
        if key == "crashes":
            return [self.crashes[cell][run] for run in runs]
        rewards = self.rewards[key.removeprefix("reward_")].get(cell, {})
        return [rewards.get(run, math.nan) for run in runs]

    def counts(self, cell: Cell) -> dict[str, int]:
        """Runs per method in ``cell``."""
        out: dict[str, int] = defaultdict(int)
        for method, _ in self.crashes.get(cell, {}):
            out[method] += 1
        return dict(out)


def aggregate(evals: Observations) -> Aggregates:
    """The paper aggregates of a study's evaluations."""
    groups = evals.goal_groups()
    return Aggregates(evals.aggregates("crashes"),
                      {g: evals.aggregates(f"goal_reward/{g}") for g in groups}, groups,
                      sorted({o.method for o in evals.rows}))


def paper_table(agg: Aggregates) -> list[dict]:
    """``table_paper``: per cell and method, crashes and rewards, mean ± SE over seeds."""
    table = []
    for cell in sorted(agg.crashes):
        for s in agg.methods:
            vals = [v for (name, _), v in agg.crashes[cell].items() if name == s]
            if not vals:
                continue
            m, se = mean_se(vals)
            row = {"terrain": cell[0], "goal_period": cell[1], "method": s, "seeds": len(vals),
                   "crashes_mean": m, "crashes_se": se}
            for g in agg.groups:
                rv = [v for (name, _), v in agg.rewards[g].get(cell, {}).items() if name == s]
                rm, rse = mean_se(rv) if rv else (float("nan"), float("nan"))
                row[f"reward_{g}_mean"], row[f"reward_{g}_se"] = rm, rse
            table.append(row)
    return table


def robust_table(agg: Aggregates, reference: str) -> list[dict]:
    """``table_robust``: IQM, its bootstrap CI and P(``reference`` has fewer crashes)."""
    robust = []
    for cell in sorted(agg.crashes):
        ref = [v for (name, _), v in agg.crashes[cell].items() if name == reference]
        for s in agg.methods:
            vals = [v for (name, _), v in agg.crashes[cell].items() if name == s]
            if not vals:
                continue
            lo, hi = bootstrap_ci(vals)
            poi = probability_of_improvement(ref, vals) if ref and s != reference else None
            robust.append({"terrain": cell[0], "goal_period": cell[1], "method": s,
                           "iqm": iqm(vals), "ci_low": lo, "ci_high": hi,
                           "p_improvement": poi})
    return robust


def final_table(finals: Observations) -> list[dict]:
    """``table_final``: each run's final policy per cell, mean ± SE over seeds (none: [])."""
    records = finals.records()
    runs: dict[tuple, dict[tuple[str, int], dict]] = defaultdict(dict)
    for r in records:  # a cell repeated within one run keeps its later record
        runs[(r["terrain"], r["goal_period"])][(r["sampler"], r["seed"])] = r
    groups = finals.goal_groups()
    table = []
    for cell in sorted(runs):
        for s in sorted({name for name, _ in runs[cell]}):
            recs = [r for (name, _), r in sorted(runs[cell].items()) if name == s]
            m, se = mean_se([r["crashes"] for r in recs])
            row = {"terrain": cell[0], "goal_period": cell[1], "method": s, "seeds": len(recs),
                   "crashes_mean": m, "crashes_se": se}
            for g in groups:
                vals = [r[f"goal_reward/{g}"] for r in recs if f"goal_reward/{g}" in r]
                rm, rse = mean_se(vals) if vals else (float("nan"), float("nan"))
                row[f"reward_{g}_mean"], row[f"reward_{g}_se"] = rm, rse
            table.append(row)
    return table
