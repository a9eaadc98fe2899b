"""The fear at other thresholds: each collected DEIMOS run's rescoring, averaged over its tail.

``deimos collect`` keeps, per run with a threshold rule, its checkpoints' fear networks
rescored at other thresholds (``fear_thresholds.csv``, :mod:`deimos.study.grid.rescore`, which
says what each fraction means). Here each run's checkpoints of its last :data:`TAIL` of
iterations are averaged, then the runs of each method: mean ± SE over seeds.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from deimos.study.analysis.stats import mean_se
from deimos.study.grid.rescore import Rescored

__all__ = ["TAIL", "ThresholdSummary", "summarise", "tail_means"]

TAIL = 0.25
"""The share of training (by iteration) whose checkpoints the report averages."""


def tail_means(table: dict[int, Rescored], tail: float = TAIL,
               ) -> tuple[dict[float, tuple[float, float, float]], float]:
    """Mean fractions per τ and mean state share over the checkpoints of the last ``tail``."""
    last = max(table)
    rows = [r for it, r in table.items() if it >= last * (1 - tail)]
    taus = rows[0].fractions
    means = {t: tuple(float(np.mean([r.fractions[t][k] for r in rows])) for k in range(3))
             for t in taus}
    return means, float(np.mean([r.state_share for r in rows]))


@dataclass(frozen=True)
class ThresholdSummary:
    """One method's runs at other thresholds, mean ± SE over seeds."""

    seeds: int
    state_share: tuple[float, float]
    fractions: dict[float, list[tuple[float, float]]]
    """τ -> (mean, SE) of the shares passing, falling back and mixed."""


def summarise(rescored: Mapping[str, list[dict[int, Rescored]]]) -> dict[str, ThresholdSummary]:
    """Per method with a non-empty table, its :class:`ThresholdSummary`, by method name."""
    out = {}
    for variant in sorted(rescored):
        tails = [tail_means(t) for t in rescored[variant] if t]
        if not tails:
            continue
        out[variant] = ThresholdSummary(
            len(tails), mean_se([s for _, s in tails]),
            {t: [mean_se([f[t][k] for f, _ in tails if t in f]) for k in range(3)]
             for t in tails[0][0]})
    return out
